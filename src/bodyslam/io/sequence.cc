#include "bodyslam/io/sequence.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <regex>
#include <set>
#include <system_error>

#include "bodyslam/core/error.h"
#include "bodyslam/core/file_util.h"
#include "bodyslam/core/log.h"
#include "bodyslam/io/image_io.h"
#include "bodyslam/io/video.h"

namespace bodyslam::io {
namespace fs = std::filesystem;
namespace {

// Distortion vector lengths OpenCV's camera model accepts.
const std::set<size_t> kDistortionSizes = {0, 4, 5, 8, 12, 14};

// Image extensions OpenCV's imgcodecs reads (lower case).
const std::set<std::string> kImageExtensions = {
    ".png", ".jpg", ".jpeg", ".jpe", ".bmp", ".dib", ".tif", ".tiff", ".webp", ".ppm", ".pgm",
    ".pbm", ".pnm", ".pxm",  ".sr",  ".ras", ".jp2", ".exr", ".hdr",  ".pic",  ".pfm"};

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

bool IsImageFile(const fs::directory_entry& entry) {
  const std::string name = entry.path().filename().string();
  if (name.empty() || name[0] == '.') return false;
  std::error_code ec;
  return entry.is_regular_file(ec) &&
         kImageExtensions.count(Lower(entry.path().extension().string()));
}

// Image files of `dir` sorted by file name, as paths relative to `root`.
std::vector<fs::path> ListImages(const fs::path& root, const fs::path& dir) {
  std::vector<fs::path> files;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(root / dir, ec)) {
    if (IsImageFile(entry)) files.push_back(dir / entry.path().filename());
  }
  if (ec) throw Error(Str((root / dir).string(), ": cannot list folder: ", ec.message()));
  std::sort(files.begin(), files.end(),
            [](const fs::path& a, const fs::path& b) { return a.filename() < b.filename(); });
  return files;
}

std::string Where(const fs::path& path, const YAML::Node& node) {
  const YAML::Mark mark = node.Mark();
  if (mark.line >= 0) return Str(path.string(), ":", mark.line + 1);
  return path.string();
}

template <typename T>
T Scalar(const fs::path& path, const YAML::Node& node, const char* key) {
  if (!node.IsScalar()) {
    throw Error(Str(Where(path, node), ": key '", key, "': expected a number"));
  }
  try {
    return node.as<T>();
  } catch (const YAML::Exception&) {
    throw Error(Str(Where(path, node), ": key '", key, "': expected ",
                    std::is_integral_v<T> ? "an integer" : "a number", ", got '", node.Scalar(),
                    "'"));
  }
}

std::string FormatDouble(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.17g", v);
  return buf;
}

bool IsVideoPath(const fs::path& path) {
  std::error_code ec;
  return fs::is_regular_file(path, ec);
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Intrinsics
// ---------------------------------------------------------------------------------------------

Eigen::Matrix3d Intrinsics::K() const {
  Eigen::Matrix3d k;
  k << fx, 0, cx, 0, fy, cy, 0, 0, 1;
  return k;
}

void Intrinsics::Check(const std::string& where) const {
  const auto require = [&](bool ok, const char* key, const std::string& what) {
    if (!ok) throw Error(Str(where, ": key '", key, "': ", what));
  };
  require(width > 0, "width", Str("must be > 0, got ", width));
  require(height > 0, "height", Str("must be > 0, got ", height));
  require(std::isfinite(fx) && fx > 0, "fx", Str("must be > 0, got ", fx));
  require(std::isfinite(fy) && fy > 0, "fy", Str("must be > 0, got ", fy));
  require(std::isfinite(cx), "cx", Str("must be finite, got ", cx));
  require(std::isfinite(cy), "cy", Str("must be finite, got ", cy));
  require(std::isfinite(depth_unit_m) && depth_unit_m > 0, "depth_unit_m",
          Str("must be > 0, got ", depth_unit_m));
  require(std::isfinite(fps) && fps > 0, "fps", Str("must be > 0, got ", fps));
  require(num_frames >= -1, "num_frames", Str("must be >= 0 (or -1 = unknown), got ", num_frames));
  require(kDistortionSizes.count(distortion.size()) > 0, "distortion",
          Str("must hold 4, 5, 8, 12 or 14 coefficients (OpenCV order), got ", distortion.size()));
  for (double d : distortion) require(std::isfinite(d), "distortion", "must be finite");
}

static Intrinsics ReadIntrinsicsYaml(const fs::path& path);

Intrinsics ReadIntrinsics(const fs::path& path) {
  try {
    return ReadIntrinsicsYaml(path);
  } catch (const YAML::Exception& e) {  // anything yaml-cpp throws that was not caught below
    const std::string where =
        e.mark.line >= 0 ? Str(path.string(), ":", e.mark.line + 1) : path.string();
    throw Error(Str(where, ": ", e.msg));
  }
}

static Intrinsics ReadIntrinsicsYaml(const fs::path& path) {
  const std::string text = ReadFileToString(path);
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    throw Error(Str(path.string(), ":", e.mark.line + 1, ": YAML syntax error: ", e.msg));
  }
  if (!root.IsMap()) throw Error(Str(path.string(), ": expected a YAML mapping of intrinsics"));

  Intrinsics intr;
  const auto required = [&](const char* key) {
    const YAML::Node node = root[key];
    if (!node) throw Error(Str(path.string(), ": missing required key '", key, "'"));
    return node;
  };
  intr.width = Scalar<int>(path, required("width"), "width");
  intr.height = Scalar<int>(path, required("height"), "height");
  intr.fx = Scalar<double>(path, required("fx"), "fx");
  intr.fy = Scalar<double>(path, required("fy"), "fy");
  intr.cx = Scalar<double>(path, required("cx"), "cx");
  intr.cy = Scalar<double>(path, required("cy"), "cy");
  if (const YAML::Node n = root["depth_unit_m"])
    intr.depth_unit_m = Scalar<double>(path, n, "depth_unit_m");
  if (const YAML::Node n = root["fps"]) intr.fps = Scalar<double>(path, n, "fps");
  if (const YAML::Node n = root["num_frames"]) intr.num_frames = Scalar<int>(path, n, "num_frames");
  if (const YAML::Node n = root["distortion"]) {
    if (!n.IsSequence()) {
      throw Error(Str(Where(path, n), ": key 'distortion': expected a list of numbers"));
    }
    for (const YAML::Node& v : n) intr.distortion.push_back(Scalar<double>(path, v, "distortion"));
  }
  static const std::set<std::string> kKnown = {
      "width", "height", "fx", "fy", "cx", "cy", "depth_unit_m", "fps", "num_frames", "distortion"};
  for (const auto& kv : root) {
    const std::string key = kv.first.as<std::string>();
    if (!kKnown.count(key)) {
      log::Warn(Where(path, kv.first), ": unknown intrinsics key '", key, "' ignored");
    }
  }
  intr.Check(path.string());
  return intr;
}

void WriteIntrinsics(const fs::path& path, const Intrinsics& intr) {
  intr.Check(path.string());
  std::string out;
  out += Str("width: ", intr.width, "\n");
  out += Str("height: ", intr.height, "\n");
  out += "fx: " + FormatDouble(intr.fx) + "\n";
  out += "fy: " + FormatDouble(intr.fy) + "\n";
  out += "cx: " + FormatDouble(intr.cx) + "\n";
  out += "cy: " + FormatDouble(intr.cy) + "\n";
  out += "depth_unit_m: " + FormatDouble(intr.depth_unit_m) + "\n";
  if (!intr.distortion.empty()) {
    out += "distortion: [";
    for (size_t i = 0; i < intr.distortion.size(); ++i) {
      if (i) out += ", ";
      out += FormatDouble(intr.distortion[i]);
    }
    out += "]\n";
  }
  out += "fps: " + FormatDouble(intr.fps) + "\n";
  if (intr.num_frames >= 0) out += Str("num_frames: ", intr.num_frames, "\n");
  WriteFileAtomic(path, out);
}

// ---------------------------------------------------------------------------------------------
// Sequence
// ---------------------------------------------------------------------------------------------

Sequence::~Sequence() = default;
Sequence::Sequence(Sequence&&) noexcept = default;
Sequence& Sequence::operator=(Sequence&&) noexcept = default;

Sequence Sequence::Open(const fs::path& folder_or_video, const fs::path& intrinsics) {
  Sequence seq;
  seq.path_ = folder_or_video;
  std::error_code ec;
  if (fs::is_directory(folder_or_video, ec)) {
    const fs::path intr_path =
        intrinsics.empty() ? folder_or_video / "intrinsics.yaml" : intrinsics;
    if (!fs::exists(intr_path, ec)) {
      throw Error(Str(intr_path.string(),
                      ": missing intrinsics file (a sequence folder needs "
                      "intrinsics.yaml; an incomplete folder lacks it)"));
    }
    seq.intrinsics_ = ReadIntrinsics(intr_path);
    if (!fs::is_directory(folder_or_video / "rgb", ec)) {
      throw Error(Str(folder_or_video.string(), ": no rgb/ folder"));
    }
    seq.rgb_files_ = ListImages(folder_or_video, "rgb");
    if (seq.rgb_files_.empty()) {
      throw Error(Str((folder_or_video / "rgb").string(), ": no image files"));
    }
    if (fs::is_directory(folder_or_video / "depth", ec)) {
      seq.depth_files_ = ListImages(folder_or_video, "depth");
      if (!seq.depth_files_.empty() && seq.depth_files_.size() != seq.rgb_files_.size()) {
        throw Error(Str((folder_or_video / "depth").string(), ": holds ", seq.depth_files_.size(),
                        " images but rgb/ holds ", seq.rgb_files_.size()));
      }
      for (size_t i = 0; i < seq.depth_files_.size(); ++i) {
        if (seq.depth_files_[i].stem() != seq.rgb_files_[i].stem()) {
          log::Warn(folder_or_video.string(), ": depth and rgb file names differ (",
                    seq.depth_files_[i].generic_string(), " vs ",
                    seq.rgb_files_[i].generic_string(), "); pairing them by order");
          break;
        }
      }
    }
    if (fs::exists(folder_or_video / "groundtruth.txt", ec)) {
      const fs::path gt_path = folder_or_video / "groundtruth.txt";
      seq.groundtruth_ = ReadTumTrajectory(gt_path);
      if (seq.groundtruth_.size() != seq.rgb_files_.size()) {
        throw Error(Str(gt_path.string(), ": holds ", seq.groundtruth_.size(),
                        " poses but rgb/ holds ", seq.rgb_files_.size(),
                        " frames (line i must pair with frame i)"));
      }
    }
    if (seq.intrinsics_.num_frames >= 0 &&
        static_cast<size_t>(seq.intrinsics_.num_frames) != seq.rgb_files_.size()) {
      log::Warn(intr_path.string(), ": num_frames is ", seq.intrinsics_.num_frames,
                " but rgb/ holds ", seq.rgb_files_.size(), " frames; using the frames found");
    }
    seq.intrinsics_.num_frames = static_cast<int>(seq.rgb_files_.size());
    return seq;
  }
  if (!IsVideoPath(folder_or_video)) {
    throw Error(Str(folder_or_video.string(), ": no such sequence folder or video file"));
  }

  // A video file.
  seq.is_video_ = true;
  fs::path intr_path = intrinsics;
  if (intr_path.empty()) {
    const fs::path candidates[] = {
        fs::path(folder_or_video.string() + ".intrinsics.yaml"),
        folder_or_video.parent_path() / (folder_or_video.stem().string() + ".intrinsics.yaml"),
        folder_or_video.parent_path() / "intrinsics.yaml"};
    for (const fs::path& c : candidates) {
      if (fs::exists(c, ec)) {
        intr_path = c;
        break;
      }
    }
    if (intr_path.empty()) {
      throw Error(Str(folder_or_video.string(), ": no intrinsics for the video (looked for ",
                      candidates[0].string(), ", ", candidates[1].string(), " and ",
                      candidates[2].string(), "; or pass one explicitly)"));
    }
  }
  seq.intrinsics_ = ReadIntrinsics(intr_path);
  seq.video_ = std::make_unique<VideoReader>(folder_or_video);
  if (seq.video_->width() != seq.intrinsics_.width ||
      seq.video_->height() != seq.intrinsics_.height) {
    throw Error(Str(folder_or_video.string(), ": frames are ", seq.video_->width(), "x",
                    seq.video_->height(), " but ", intr_path.string(), " says ",
                    seq.intrinsics_.width, "x", seq.intrinsics_.height));
  }
  seq.video_frames_ = static_cast<size_t>(seq.video_->frame_count());
  seq.intrinsics_.fps = seq.video_->fps();  // a video's timestamps use its own fps
  seq.intrinsics_.num_frames = seq.video_->frame_count();
  return seq;
}

size_t Sequence::size() const { return is_video_ ? video_frames_ : rgb_files_.size(); }

void Sequence::CheckIndex(size_t i) const {
  if (i >= size()) {
    throw Error(Str(path_.string(), ": frame ", i, " out of range (", size(), " frames)"));
  }
}

cv::Mat Sequence::Rgb(size_t i) const {
  CheckIndex(i);
  cv::Mat image;
  if (is_video_) {
    image = video_->Read(static_cast<int>(i));
  } else {
    image = ReadColorImage(path_ / rgb_files_[i], rgb_files_[i].generic_string());
  }
  if (image.cols != intrinsics_.width || image.rows != intrinsics_.height) {
    throw Error(Str(FrameName(i), ": image is ", image.cols, "x", image.rows,
                    " but the intrinsics say ", intrinsics_.width, "x", intrinsics_.height));
  }
  return image;
}

cv::Mat Sequence::Depth(size_t i) const {
  CheckIndex(i);
  if (!has_depth()) throw Error(Str(path_.string(), ": the sequence has no depth/ folder"));
  cv::Mat depth = ReadDepthPng(path_ / depth_files_[i], intrinsics_.depth_unit_m,
                               depth_files_[i].generic_string());
  if (depth.cols != intrinsics_.width || depth.rows != intrinsics_.height) {
    throw Error(Str(depth_files_[i].generic_string(), ": depth is ", depth.cols, "x", depth.rows,
                    " but the intrinsics say ", intrinsics_.width, "x", intrinsics_.height));
  }
  return depth;
}

double Sequence::Timestamp(size_t i) const {
  CheckIndex(i);
  if (has_groundtruth()) return groundtruth_[i].timestamp;
  return static_cast<double>(i) / intrinsics_.fps;
}

std::string Sequence::FrameName(size_t i) const {
  if (is_video_) return Str(path_.filename().string(), "#", i);
  if (i < rgb_files_.size()) return rgb_files_[i].generic_string();
  return Str("frame ", i);
}

// ---------------------------------------------------------------------------------------------
// SequenceWriter
// ---------------------------------------------------------------------------------------------

namespace {

std::string FrameFile(size_t index) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%06zu.png", index);
  return buf;
}

// Removes the files an earlier writer would have written into `dir` (`NNNNNN.png`), so that a
// rewritten sequence with fewer frames does not keep stale ones. Other files are left alone.
void RemoveOwnFrames(const fs::path& dir) {
  static const std::regex kFrameName("[0-9]{6}\\.png");
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return;
  std::vector<fs::path> stale;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    if (std::regex_match(entry.path().filename().string(), kFrameName))
      stale.push_back(entry.path());
  }
  for (const fs::path& p : stale) fs::remove(p, ec);
}

}  // namespace

SequenceWriter::SequenceWriter(const fs::path& dir, const Intrinsics& intr)
    : dir_(dir), intrinsics_(intr) {
  intrinsics_.Check(Str(dir.string(), " (intrinsics to write)"));
  EnsureDirectory(dir / "rgb");
  std::error_code ec;
  fs::remove(dir / "intrinsics.yaml", ec);  // first: the folder reads as incomplete from now on
  fs::remove(dir / "groundtruth.txt", ec);
  RemoveOwnFrames(dir / "rgb");
  RemoveOwnFrames(dir / "depth");
}

void SequenceWriter::Add(const cv::Mat& bgr, const cv::Mat& depth_m, double timestamp,
                         const std::optional<geometry::Pose3>& world_from_cam) {
  if (finished_) throw Error(Str(dir_.string(), ": SequenceWriter::Add after Finish()"));
  const std::string name = FrameFile(count_);
  if (bgr.type() != CV_8UC3 || bgr.cols != intrinsics_.width || bgr.rows != intrinsics_.height) {
    throw Error(Str(dir_.string(), ": rgb/", name, ": expected CV_8UC3 of ", intrinsics_.width, "x",
                    intrinsics_.height, ", got ", bgr.cols, "x", bgr.rows, " with ", bgr.channels(),
                    " channel(s)"));
  }
  const bool has_depth = !depth_m.empty();
  const bool has_pose = world_from_cam.has_value();
  if (!has_depth_) has_depth_ = has_depth;
  if (!has_pose_) has_pose_ = has_pose;
  if (*has_depth_ != has_depth) {
    throw Error(
        Str(dir_.string(), ": depth/", name, ": either every frame has depth or none does"));
  }
  if (*has_pose_ != has_pose) {
    throw Error(
        Str(dir_.string(), ": frame ", count_, ": either every frame has a pose or none does"));
  }
  if (!std::isfinite(timestamp)) {
    throw Error(Str(dir_.string(), ": frame ", count_, ": non-finite timestamp"));
  }
  WriteImage(dir_ / "rgb" / name, bgr);
  if (has_depth) {
    if (depth_m.cols != intrinsics_.width || depth_m.rows != intrinsics_.height) {
      throw Error(Str(dir_.string(), ": depth/", name, ": expected ", intrinsics_.width, "x",
                      intrinsics_.height, ", got ", depth_m.cols, "x", depth_m.rows));
    }
    if (count_ == 0) EnsureDirectory(dir_ / "depth");
    WriteDepthPng(dir_ / "depth" / name, depth_m, intrinsics_.depth_unit_m);
  }
  if (has_pose) groundtruth_.push_back(StampedPose{timestamp, *world_from_cam});
  ++count_;
}

void SequenceWriter::Finish() {
  if (finished_) return;
  if (count_ == 0) throw Error(Str(dir_.string(), ": no frames were added"));
  if (has_pose_ && *has_pose_) WriteTumTrajectory(dir_ / "groundtruth.txt", groundtruth_);
  Intrinsics intr = intrinsics_;
  intr.num_frames = static_cast<int>(count_);
  WriteIntrinsics(dir_ / "intrinsics.yaml", intr);  // last: marks the folder complete
  finished_ = true;
}

}  // namespace bodyslam::io
