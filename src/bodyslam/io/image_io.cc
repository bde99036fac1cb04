#include "bodyslam/io/image_io.h"

#include <cmath>
#include <cstdint>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "bodyslam/core/error.h"
#include "bodyslam/core/file_util.h"
#include "bodyslam/core/log.h"

namespace bodyslam::io {
namespace {

constexpr double kMaxDepthUnits = 65535.0;  // largest value of a 16-bit PNG

std::string Name(const std::filesystem::path& path, const std::string& display_name) {
  return display_name.empty() ? path.string() : display_name;
}

// Decodes the file's bytes; Error naming the file when it is missing or cannot be decoded.
cv::Mat Decode(const std::filesystem::path& path, const std::string& name, int flags) {
  std::string bytes;
  try {
    bytes = ReadFileToString(path);
  } catch (const Error&) {
    throw Error(Str(name, ": cannot read image file (missing or unreadable)"));
  }
  if (bytes.empty()) throw Error(Str(name, ": empty image file"));
  cv::Mat image;
  try {
    const cv::Mat buffer(1, static_cast<int>(bytes.size()), CV_8UC1, bytes.data());
    image = cv::imdecode(buffer, flags);
  } catch (const cv::Exception& e) {
    throw Error(Str(name, ": cannot decode image (", e.what(), ")"));
  }
  if (image.empty())
    throw Error(Str(name, ": cannot decode image (corrupt, truncated or not an image)"));
  return image;
}

}  // namespace

cv::Mat ReadColorImage(const std::filesystem::path& path, const std::string& display_name) {
  const std::string name = Name(path, display_name);
  // IMREAD_COLOR: 3-channel 8-bit BGR; grey is expanded, alpha dropped, 16-bit scaled down.
  cv::Mat image = Decode(path, name, cv::IMREAD_COLOR);
  if (image.type() != CV_8UC3) throw Error(Str(name, ": decoded to an unexpected image type"));
  return image;
}

void WriteImage(const std::filesystem::path& path, const cv::Mat& image) {
  if (image.empty()) throw Error(Str(path.string(), ": cannot write an empty image"));
  std::vector<uchar> buffer;
  bool ok = false;
  try {
    ok = cv::imencode(path.extension().string(), image, buffer);
  } catch (const cv::Exception& e) {
    throw Error(Str(path.string(), ": cannot encode image (", e.what(), ")"));
  }
  if (!ok) throw Error(Str(path.string(), ": cannot encode image"));
  WriteFileAtomic(path, std::string(buffer.begin(), buffer.end()));
}

cv::Mat ReadDepthPng(const std::filesystem::path& path, double depth_unit_m,
                     const std::string& display_name) {
  const std::string name = Name(path, display_name);
  if (!(depth_unit_m > 0)) throw Error(Str(name, ": depth_unit_m must be > 0, got ", depth_unit_m));
  const cv::Mat raw = Decode(path, name, cv::IMREAD_UNCHANGED);
  if (raw.type() != CV_16UC1) {
    throw Error(Str(name, ": depth must be a single-channel 16-bit PNG, got ", raw.channels(),
                    " channel(s) of ", raw.elemSize1() * 8, "-bit"));
  }
  cv::Mat depth;
  raw.convertTo(depth, CV_32F, depth_unit_m);
  return depth;
}

void WriteDepthPng(const std::filesystem::path& path, const cv::Mat& depth_m, double depth_unit_m) {
  if (!(depth_unit_m > 0)) {
    throw Error(Str(path.string(), ": depth_unit_m must be > 0, got ", depth_unit_m));
  }
  if (depth_m.empty() || depth_m.channels() != 1 ||
      (depth_m.depth() != CV_32F && depth_m.depth() != CV_64F)) {
    throw Error(
        Str(path.string(), ": depth to write must be a non-empty CV_32FC1 or CV_64FC1 image"));
  }
  cv::Mat depth;
  depth_m.convertTo(depth, CV_64F);
  cv::Mat raw(depth.size(), CV_16UC1);
  int64_t overflow = 0;
  double max_overflow = 0;
  for (int r = 0; r < depth.rows; ++r) {
    const double* in = depth.ptr<double>(r);
    uint16_t* out = raw.ptr<uint16_t>(r);
    for (int c = 0; c < depth.cols; ++c) {
      const double d = in[c];
      uint16_t v = 0;
      if (std::isfinite(d) && d > 0) {
        const double units = std::round(d / depth_unit_m);
        if (units > kMaxDepthUnits) {
          ++overflow;
          max_overflow = std::max(max_overflow, d);
        } else {
          v = static_cast<uint16_t>(units);
        }
      }
      out[c] = v;
    }
  }
  if (overflow > 0) {
    log::Warn(path.string(), ": ", overflow, " depth value(s) up to ", max_overflow,
              " m exceed the 16-bit range (", kMaxDepthUnits * depth_unit_m,
              " m at depth_unit_m = ", depth_unit_m, ") and were written as 0 (invalid)");
  }
  WriteImage(path, raw);
}

}  // namespace bodyslam::io
