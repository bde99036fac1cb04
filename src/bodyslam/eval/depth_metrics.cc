#include "bodyslam/eval/depth_metrics.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "bodyslam/core/error.h"
#include "bodyslam/core/log.h"
#include "bodyslam/io/image_io.h"
#include "bodyslam/io/sequence.h"

namespace bodyslam::eval {
namespace {

namespace fs = std::filesystem;

// numpy.median of a copy.
double Median(std::vector<double> v) {
  const size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + mid, v.end());
  const double upper = v[mid];
  if (v.size() % 2 == 1) return upper;
  const double lower = *std::max_element(v.begin(), v.begin() + mid);
  return 0.5 * (lower + upper);
}

bool IsDepthFile(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
  return ext == ".png" || ext == ".exr" || ext == ".tif" || ext == ".tiff" || ext == ".pfm";
}

struct DepthFolder {
  fs::path dir;                           // folder holding the files
  double unit_m = 1e-3;                   // 16-bit PNG unit
  std::map<std::string, fs::path> files;  // stem -> path
};

DepthFolder OpenDepthFolder(const fs::path& given, double unit_m, const char* role) {
  DepthFolder f;
  f.dir = given;
  fs::path intrinsics;
  if (fs::is_directory(given / "depth")) {
    f.dir = given / "depth";
    if (fs::exists(given / "intrinsics.yaml")) intrinsics = given / "intrinsics.yaml";
  } else if (fs::exists(given / "intrinsics.yaml")) {
    intrinsics = given / "intrinsics.yaml";
  } else if (fs::exists(given.parent_path() / "intrinsics.yaml")) {
    intrinsics = given.parent_path() / "intrinsics.yaml";
  }
  if (!fs::is_directory(f.dir)) throw Error(Str(role, " depth folder ", given, " does not exist"));
  if (unit_m > 0) {
    f.unit_m = unit_m;
  } else if (!intrinsics.empty()) {
    f.unit_m = io::ReadIntrinsics(intrinsics).depth_unit_m;
  }
  for (const auto& entry : fs::directory_iterator(f.dir)) {
    if (entry.is_regular_file() && IsDepthFile(entry.path())) {
      f.files[entry.path().stem().string()] = entry.path();
    }
  }
  if (f.files.empty()) throw Error(Str(role, " depth folder ", f.dir, " holds no depth images"));
  return f;
}

cv::Mat ReadDepthAny(const fs::path& path, double unit_m, const std::string& name) {
  const cv::Mat raw = cv::imread(path.string(), cv::IMREAD_ANYDEPTH | cv::IMREAD_UNCHANGED);
  if (raw.empty()) throw Error(Str(name, ": cannot read the depth image"));
  if (raw.channels() != 1) throw Error(Str(name, ": depth must have one channel"));
  if (raw.depth() == CV_16U) return io::ReadDepthPng(path, unit_m, name);
  if (raw.depth() == CV_32F || raw.depth() == CV_64F) {
    cv::Mat m;
    raw.convertTo(m, CV_32F);
    return m;
  }
  throw Error(Str(name, ": depth must be 16-bit (units) or floating point (metres)"));
}

}  // namespace

void DepthEvalOptions::Visit(OptionVisitor& v) {
  v.Enum("preset", preset, kDepthPresetNames,
         "Depth range preset: hamlyn 1-300 mm, scared (0, 150 mm), none 1 mm - 80 m.\n"
         "scared = SCARED as its peers evaluate it: MIN_DEPTH = 1e-3 mm, MAX_DEPTH = 150 mm (so\n"
         "only gt == 0 is masked at the bottom); none = monodepth2's 1e-3 m - 80 m.");
  v.Field("min_depth", min_depth,
          "Lower depth bound in metres (mask gt > min, clamp pred to [min, max]); -1 = preset.\n"
          "A value >= 0 overrides the preset.");
  v.Field("max_depth", max_depth,
          "Upper depth bound in metres (mask gt < max, clamp pred to [min, max]); -1 = preset.\n"
          "A value >= 0 overrides the preset.");
  v.Enum("median_scaling", median_scaling, kMedianScalingNames,
         "Per-image median scaling of the prediction (auto = on for presets, off for none).\n"
         "pred *= median(gt) / median(pred) on the masked pixels.");
  v.Field("pred_scale", pred_scale,
          "Fixed factor applied to predictions before median scaling (pred_depth_scale_factor).");
}

void DepthEvalOptions::Check() const {
  CheckOption(min_depth >= 0 || min_depth == -1, "min_depth", "must be >= 0 (or -1 = preset)");
  CheckOption(max_depth > 0 || max_depth == -1, "max_depth", "must be > 0 (or -1 = preset)");
  const DepthEvalOptions r = Resolved();
  CheckOption(r.max_depth > r.min_depth, "max_depth",
              Str("must be > min_depth (", r.min_depth, " m)"));
  CHECK_OPTION_GT(pred_scale, 0);
}

bool DepthEvalOptions::MedianScale() const {
  if (median_scaling == MedianScaling::kAuto) return preset != DepthPreset::kNone;
  return median_scaling == MedianScaling::kOn;
}

DepthEvalOptions DepthEvalOptions::Resolved() const {
  DepthEvalOptions o = *this;
  double lo = 1e-3, hi = 80.0;  // monodepth2's KITTI defaults
  if (preset == DepthPreset::kHamlyn) {
    lo = 1e-3;  // 1 mm
    hi = 0.3;   // 300 mm
  } else if (preset == DepthPreset::kScared) {
    lo = 1e-6;  // the peers' MIN_DEPTH = 1e-3 in millimetres: only gt = 0 is masked
    hi = 0.15;  // 150 mm
  }
  if (o.min_depth < 0) o.min_depth = lo;
  if (o.max_depth < 0) o.max_depth = hi;
  return o;
}

std::optional<DepthErrors> ComputeDepthErrors(const cv::Mat& gt_in, const cv::Mat& pred_in,
                                              const DepthEvalOptions& options) {
  options.Check();
  const DepthEvalOptions o = options.Resolved();
  if (gt_in.empty() || pred_in.empty()) throw Error("depth metrics: empty depth map");
  if (gt_in.channels() != 1 || pred_in.channels() != 1) {
    throw Error("depth metrics: depth maps must have one channel");
  }
  cv::Mat gt, pred;
  gt_in.convertTo(gt, CV_64F);
  pred_in.convertTo(pred, CV_64F);
  if (pred.size() != gt.size()) cv::resize(pred, pred, gt.size(), 0, 0, cv::INTER_LINEAR);

  std::vector<double> g, p;
  g.reserve(gt.total());
  p.reserve(gt.total());
  for (int r = 0; r < gt.rows; ++r) {
    const double* gr = gt.ptr<double>(r);
    const double* pr = pred.ptr<double>(r);
    for (int c = 0; c < gt.cols; ++c) {
      if (std::isfinite(gr[c]) && std::isfinite(pr[c]) && gr[c] > o.min_depth &&
          gr[c] < o.max_depth) {
        g.push_back(gr[c]);
        p.push_back(pr[c] * o.pred_scale);
      }
    }
  }
  if (g.empty()) return std::nullopt;
  DepthErrors e;
  e.valid_pixels = g.size();
  if (o.MedianScale()) {
    e.scale_ratio = Median(g) / Median(p);
    for (double& v : p) v *= e.scale_ratio;
  }
  for (double& v : p) v = std::clamp(v, o.min_depth, o.max_depth);
  const double n = static_cast<double>(g.size());
  double abs_rel = 0, sq_rel = 0, sq = 0, sq_log = 0, a1 = 0, a2 = 0, a3 = 0;
  for (size_t i = 0; i < g.size(); ++i) {
    const double d = g[i] - p[i];
    abs_rel += std::abs(d) / g[i];
    sq_rel += d * d / g[i];
    sq += d * d;
    const double dl = std::log(g[i]) - std::log(p[i]);
    sq_log += dl * dl;
    const double thresh = std::max(g[i] / p[i], p[i] / g[i]);
    a1 += thresh < 1.25;
    a2 += thresh < 1.25 * 1.25;
    a3 += thresh < 1.25 * 1.25 * 1.25;
  }
  e.abs_rel = abs_rel / n;
  e.sq_rel = sq_rel / n;
  e.rmse = std::sqrt(sq / n);
  e.rmse_log = std::sqrt(sq_log / n);
  e.a1 = a1 / n;
  e.a2 = a2 / n;
  e.a3 = a3 / n;
  return e;
}

DepthErrors MeanDepthErrors(const std::vector<DepthImageResult>& per_image) {
  DepthErrors m;
  if (per_image.empty()) return m;
  std::vector<double> ratios;
  for (const auto& im : per_image) {
    const DepthErrors& e = im.errors;
    m.abs_rel += e.abs_rel;
    m.sq_rel += e.sq_rel;
    m.rmse += e.rmse;
    m.rmse_log += e.rmse_log;
    m.a1 += e.a1;
    m.a2 += e.a2;
    m.a3 += e.a3;
    m.valid_pixels += e.valid_pixels;
    ratios.push_back(e.scale_ratio);
  }
  const double n = static_cast<double>(per_image.size());
  m.abs_rel /= n;
  m.sq_rel /= n;
  m.rmse /= n;
  m.rmse_log /= n;
  m.a1 /= n;
  m.a2 /= n;
  m.a3 /= n;
  m.scale_ratio = Median(ratios);
  return m;
}

DepthEvalResult EvaluateDepthFolders(const fs::path& gt_dir, const fs::path& pred_dir,
                                     const DepthEvalOptions& options, double gt_unit_m,
                                     double pred_unit_m) {
  const DepthFolder gt = OpenDepthFolder(gt_dir, gt_unit_m, "ground-truth");
  const DepthFolder pred = OpenDepthFolder(pred_dir, pred_unit_m, "predicted");
  DepthEvalResult result;
  for (const auto& [stem, gt_path] : gt.files) {
    const auto it = pred.files.find(stem);
    const std::string gt_name = fs::relative(gt_path, gt_dir).string();
    if (it == pred.files.end()) {
      throw Error(Str(gt_name, ": no prediction named ", stem, ".* in ", pred.dir));
    }
    const cv::Mat g = ReadDepthAny(gt_path, gt.unit_m, gt_name);
    const cv::Mat p =
        ReadDepthAny(it->second, pred.unit_m, fs::relative(it->second, pred_dir).string());
    const auto e = ComputeDepthErrors(g, p, options);
    if (!e) {
      log::Warn(gt_name, ": no ground-truth pixel inside the depth range; image skipped");
      ++result.skipped;
      continue;
    }
    result.per_image.push_back({gt_name, *e});
  }
  if (result.per_image.empty()) {
    throw Error(Str("depth evaluation: no image of ", gt.dir, " has valid ground truth"));
  }
  result.mean = MeanDepthErrors(result.per_image);
  return result;
}

}  // namespace bodyslam::eval
