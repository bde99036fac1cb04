// Rectified Hamlyn. Sources:
//  [H1] D. Recasens et al., "Endo-Depth-and-Motion", RA-L 2021, and its README
//       (github.com/UZ-SLAMLab/Endo-Depth-and-Motion): "the depth ... is in [mm] and in image
//       format uint16. The saturation depth is 300 [mm]"; tracking test data laid out as
//       rectifiedNN/{color, depth, intrinsics.txt}.
//  [H2] The training/evaluation layout used by AF-SfMLearner and EndoDAC loaders:
//       rectifiedNN/image01/NNNNNNNNNN.jpg (left), image02/ (right), depth01/, depth02/ (uint16
//       mm), sometimes nested as rectifiedNN/rectifiedNN/; calibration NN/intrinsics.txt (3x3,
//       or 3x4) beside extrinsics.txt. Resolutions vary: 640x480, 360x288, 720x288.
//  [H3] The depth evaluation range used by the same peers: 1-300 mm (the hamlyn preset of eval
//  depth). [H4] Users' reports and peer tables of the released calibrations (e.g. a
//  HAMLYN_INTRINSICS
//       table listing rectified01 640x480 fx 383.19 cx 155.97 cy 124.33 beside rectified06
//       640x480 fx 765.82 cx 276.47 cy 253.68 for the same rig): rectified01's file is for half
//       the resolution of its images.
#include "bodyslam/datasets/hamlyn.h"

#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <regex>

#include "bodyslam/core/error.h"
#include "bodyslam/core/log.h"
#include "bodyslam/io/image_io.h"

namespace bodyslam::datasets {

namespace fs = std::filesystem;

namespace {

constexpr double kMetresPerMm = 1e-3;  // Hamlyn depth PNGs are millimetres [H1]

// Plausibility of a calibration for the image it is used with [H4]: the principal point within
// this fraction of the image size of the centre, and a horizontal field of view in this range.
// The released calibrations of rectified04..27 (as tabulated by peers [H4]) are at most 0.17 of
// the size off-centre (rectified25-27: cx 238.6 in 720 columns) with horizontal fields of view of
// 35-81 degrees; rectified01's (cx 155.97, cy 124.33 at 640x480) is 0.26 / 0.24 off.
constexpr double kMaxCentreOffset = 0.2;
constexpr double kMinFovDeg = 20, kMaxFovDeg = 140;

// Warnings for intrinsics that do not fit a width x height image.
std::vector<std::string> CheckIntrinsicsFit(const io::Intrinsics& in, const std::string& source) {
  std::vector<std::string> warnings;
  const double cx0 = (in.width - 1) / 2.0, cy0 = (in.height - 1) / 2.0;
  const double off_x = std::abs(in.cx - cx0) / in.width, off_y = std::abs(in.cy - cy0) / in.height;
  const double fov = 2 * std::atan(in.width / (2 * in.fx)) * 180 / M_PI;
  std::string why;
  if (off_x > kMaxCentreOffset || off_y > kMaxCentreOffset) {
    why = Str("the principal point (", in.cx, ", ", in.cy, ") is ", off_x * 100, "% / ",
              off_y * 100, "% of the image size from the centre (", cx0, ", ", cy0, ")");
  }
  if (fov < kMinFovDeg || fov > kMaxFovDeg) {
    why += Str(why.empty() ? "" : "; ", "fx ", in.fx, " gives a horizontal field of view of ", fov,
               " degrees");
  }
  if (why.empty()) return warnings;
  std::string hint;
  for (const double scale : {2.0, 0.5}) {
    const double cx = (in.cx + 0.5) * scale - 0.5, cy = (in.cy + 0.5) * scale - 0.5;
    if (std::abs(cx - cx0) / in.width < 0.1 && std::abs(cy - cy0) / in.height < 0.1) {
      hint = Str("; it fits a ", in.width / scale, "x", in.height / scale,
                 " image: hamlyn.intrinsics_scale=", scale, " gives fx ", in.fx * scale, ", cx ",
                 cx, ", cy ", cy);
      break;
    }
  }
  warnings.push_back(Str(source, ": the intrinsics do not fit the ", in.width, "x", in.height,
                         " images: ", why, hint));
  return warnings;
}

struct Layout {
  fs::path root, images, depth;
};

// image01/depth01 [H2] or color/depth [H1]; a nested rectifiedNN/rectifiedNN is followed.
std::optional<Layout> FindLayout(const fs::path& dir, HamlynCamera camera) {
  const std::string n = camera == HamlynCamera::kRight ? "02" : "01";
  if (fs::is_directory(dir / ("image" + n)))
    return Layout{dir, dir / ("image" + n), dir / ("depth" + n)};
  if (fs::is_directory(dir / "color")) return Layout{dir, dir / "color", dir / "depth"};
  const fs::path nested = dir / dir.filename();
  if (dir.has_filename() && fs::is_directory(nested)) return FindLayout(nested, camera);
  return std::nullopt;
}

fs::path Clean(const fs::path& p) { return p.lexically_normal(); }

}  // namespace

void HamlynOptions::Visit(OptionVisitor& v) {
  v.Enum("camera", camera, kHamlynCameraNames,
         "Which view: left = image01 + depth01 (or color + depth), right = image02 + depth02.");
  v.Field("min_depth_mm", min_depth_mm, "Stored depth below this (mm) becomes invalid (0).");
  v.Field("max_depth_mm", max_depth_mm,
          "Stored depth above this (mm) becomes invalid (0); Endo-Depth saturates at 300 mm.");
  v.Field("fps", fps, "Frame rate for timestamps (the folders carry none).");
  v.Field("depth_unit_m", depth_unit_m,
          "Metres per unit of the written depth PNGs (1e-3 keeps the millimetres exactly).");
  v.Field("intrinsics_scale", intrinsics_scale,
          "Scale the calibration by this (2 = the file is for half the image size, as "
          "rectified01's appears to be; a warning says when a calibration does not fit): "
          "f x s, c -> (c + 0.5) s - 0.5. 1 = as stored.");
  v.Field("intrinsics", intrinsics,
          "intrinsics.txt to use; empty = DIR/intrinsics.txt, then NN/intrinsics.txt and "
          "calibration/NN/intrinsics.txt beside or above DIR.");
}

void HamlynOptions::Check() const {
  CHECK_OPTION_GE(min_depth_mm, 0);
  CHECK_OPTION_GT(max_depth_mm, min_depth_mm);
  CHECK_OPTION_GT(fps, 0);
  CHECK_OPTION_GT(depth_unit_m, 0);
  CHECK_OPTION_GT(intrinsics_scale, 0);
}

bool LooksLikeHamlyn(const fs::path& dir) {
  if (fs::is_directory(dir / "image01")) return true;
  if (fs::is_directory(dir / "color") && fs::is_regular_file(dir / "intrinsics.txt")) return true;
  return dir.has_filename() && fs::is_directory(dir / dir.filename() / "image01");
}

ConvertSummary ConvertHamlyn(const fs::path& dir_in, const fs::path& out,
                             const HamlynOptions& options, const FrameSelection& selection) {
  const fs::path dir = Clean(dir_in);
  const auto layout = FindLayout(dir, options.camera);
  if (!layout) {
    throw Error(Str(dir.string(),
                    ": not a rectified Hamlyn folder (no image01/ or color/, nor "
                    "a nested ",
                    dir.filename().string(), "/)"));
  }
  ConvertSummary summary;
  summary.kind = "hamlyn";
  summary.input = dir;
  summary.output = out;

  // Calibration: the folder's own intrinsics.txt [H1], else NN/intrinsics.txt [H2] for the
  // number NN of `rectifiedNN`, beside or above the folder (also under calibration/).
  std::vector<fs::path> candidates;
  if (!options.intrinsics.empty()) {
    candidates.push_back(options.intrinsics);
  } else {
    candidates.push_back(layout->root / "intrinsics.txt");
    candidates.push_back(dir / "intrinsics.txt");
    std::smatch m;
    const std::string name = dir.filename().string();
    if (std::regex_search(name, m, std::regex("(\\d+)$"))) {
      const std::string nn = m[1].str();
      fs::path up = dir.parent_path();
      for (int level = 0; level < 3 && !up.empty(); ++level, up = up.parent_path()) {
        candidates.push_back(up / nn / "intrinsics.txt");
        candidates.push_back(up / "calibration" / nn / "intrinsics.txt");
      }
    }
  }
  const auto intr_path = FirstExisting(candidates);
  if (!intr_path) {
    std::string tried;
    for (const auto& c : candidates) tried += "\n  " + c.string();
    throw Error(
        Str(dir.string(), ": no intrinsics.txt found (set hamlyn.intrinsics); tried:", tried));
  }
  const Eigen::Matrix3d K = ReadCameraMatrixText(*intr_path);

  const auto images =
      ListIndexedFiles(layout->images, std::regex("(\\d+)\\.(jpg|jpeg|png)", std::regex::icase));
  if (images.empty()) throw Error(Str(layout->images.string(), ": no numbered .jpg/.png frames"));
  const bool has_depth = fs::is_directory(layout->depth);
  if (!has_depth)
    summary.Warn(Str(layout->depth.string(), ": no depth folder; converting images only"));

  const cv::Mat first = io::ReadColorImage(images.front().path,
                                           Clean(fs::relative(images.front().path, dir)).string());
  io::Intrinsics intr;
  intr.width = first.cols;
  intr.height = first.rows;
  // hamlyn.intrinsics_scale: the file's camera for an image `scale` times smaller; pixel centres
  // at integers, so a principal point maps as (c + 0.5) * scale - 0.5.
  const double scale = options.intrinsics_scale;
  intr.fx = K(0, 0) * scale;
  intr.fy = K(1, 1) * scale;
  intr.cx = (K(0, 2) + 0.5) * scale - 0.5;
  intr.cy = (K(1, 2) + 0.5) * scale - 0.5;
  intr.fps = options.fps;
  for (const auto& w : CheckIntrinsicsFit(intr, intr_path->string())) summary.Warn(w);
  intr.depth_unit_m = options.depth_unit_m;

  io::SequenceWriter writer(out, intr);
  for (size_t i = 0; i < images.size() && !selection.Done(writer.size()); ++i) {
    if (!selection.Take(i, writer.size())) continue;
    const fs::path& img_path = images[i].path;
    const std::string name = fs::relative(img_path, dir).string();
    const cv::Mat bgr = i == 0 ? first : io::ReadColorImage(img_path, name);
    cv::Mat depth;
    if (has_depth) {
      const fs::path depth_path = layout->depth / (img_path.stem().string() + ".png");
      const std::string dname = fs::relative(depth_path, dir).string();
      if (!fs::is_regular_file(depth_path)) throw Error(Str(dname, ": missing depth for ", name));
      const cv::Mat stored = cv::imread(depth_path.string(), cv::IMREAD_UNCHANGED);
      if (stored.empty()) throw Error(Str(dname, ": cannot read the depth image"));
      if (stored.type() != CV_16UC1) {
        throw Error(Str(dname, ": expected a single-channel 16-bit PNG (uint16 millimetres)"));
      }
      if (stored.size() != bgr.size()) {
        throw Error(Str(dname, ": depth is ", stored.cols, "x", stored.rows, ", the image ",
                        bgr.cols, "x", bgr.rows));
      }
      depth = ScaleDepth(stored, kMetresPerMm, options.min_depth_mm, options.max_depth_mm);
    }
    writer.Add(bgr, depth, static_cast<double>(i) / options.fps, std::nullopt);
    summary.has_depth = !depth.empty();
  }
  writer.Finish();
  summary.frames = writer.size();
  summary.intrinsics = intr;
  summary.conventions = {
      Str("images: ", fs::relative(layout->images, dir).string(), "/ (",
          NameOf(options.camera, kHamlynCameraNames), " view), ordered by frame number"),
      Str("intrinsics: fx, fy, cx, cy of ", intr_path->string(), " (3x3, or the left 3x3 of a 3x4)",
          scale == 1 ? std::string(" as stored")
                     : Str(" scaled by hamlyn.intrinsics_scale = ", scale,
                           " (f x s, c -> (c + 0.5) s - 0.5)"),
          "; rectified images, no distortion"),
      Str("depth: ", fs::relative(layout->depth, dir).string(),
          "/<frame>.png uint16 millimetres -> metres; outside [", options.min_depth_mm, ", ",
          options.max_depth_mm, "] mm or 0 = invalid"),
      "poses: none (Hamlyn has no ground-truth trajectory)",
      Str("timestamps: frame position / ", options.fps, " fps"),
  };
  summary.uncertain = {
      "the depth is not measured: Recasens et al. computed it with their stereo Endo-Depth "
      "models; pixels at the 300 mm saturation depth are kept (eval's hamlyn preset excludes "
      "them, gt < 300 mm)",
      "the frame rate is not part of the folders",
  };
  if (options.camera == HamlynCamera::kRight) {
    summary.uncertain.push_back(
        "the right view uses the same intrinsics.txt (rectified pair); its baseline is not "
        "applied");
  }
  return summary;
}

}  // namespace bodyslam::datasets
