// C3VD. Sources:
//  [C1] T. L. Bobrow et al., "Colonoscopy 3D video dataset with paired depth from 2D-3D
//       registration", Medical Image Analysis 90 (2023); durrlab.github.io/C3VD: per sequence
//       `NNNN_depth.tiff` "depth along the camera frame's Z-axis, clamped between 0 and 100 mm,
//       and linearly scaled to be encoded as a 16-bit grayscale image"; `pose.txt`: one
//       flattened 4x4 camera-to-world matrix per frame (mm).
//  [C2] The C3VD renderer (github.com/DurrLab/C3VDv3, render/Render.cu, render/Intrinsics.h):
//       depth = 65535 * clamp(z / 100 mm, 0, 1); the camera model is Scaramuzza's
//       omnidirectional model, ray = (u'', v'', a0 + a2 rho^2 + a3 rho^3 + a4 rho^4) with
//       (u'', v'') = inverse([[c, e], [d, 1]]) (px - (cx, cy)), camera +x right, +y down, +z
//       forward (OpenCV's axes), pixel (0, 0) at the centre of the top-left pixel.
//  [C3] pose.txt as released: the translation is the 13th-15th value of a line, i.e. the 16
//       values are the matrix stored column by column: T(r, c) = v[4 c + r]. (The README
//       calls it "row major"; the numbers say otherwise: the last row must be 0 0 0 1.)
//  [C5] The first release's calibration, calibration/cfhq190l_omnidirectional_params/
//       cfhq190l_omnidirectional_values.txt + _format.txt: `width height cx cy a0 a2 a3 a4 e f
//       g` from Scaramuzza's MATLAB toolbox (peer loaders read it with np.loadtxt in that
//       order). Its values (cx 679.544839263292, cy 543.975887548343, e 0.999986882249990, f
//       0.00288273829525059, g -0.00296316513429569) appear in DurrLab/C3VD
//       python/exampleDataLoader.py (commit c7f97d14) as cx 678.544839263292, cy
//       542.975887548343 (1 less: 1-based MATLAB pixels to 0-based) and c, d, e = e, f, g.
//  [C4] Peer loaders: colour frames are named without zero padding (`0_color.png`), depth with
//       (`0000_depth.tiff`); C3VDv2 puts them under rgb/ and depth/; frames pair by number.
#include "bodyslam/datasets/c3vd.h"

#include <cmath>
#include <fstream>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <regex>
#include <set>
#include <sstream>

#include "bodyslam/core/error.h"
#include "bodyslam/core/log.h"
#include "bodyslam/geometry/pose.h"
#include "bodyslam/geometry/rotation.h"
#include "bodyslam/io/image_io.h"

namespace bodyslam::datasets {

namespace fs = std::filesystem;

namespace {

constexpr double kMetresPerMm = 1e-3;
constexpr double kDepthRangeMm = 100.0;   // [C1, C2]
constexpr double kDepthLevels = 65535.0;  // uint16 full scale [C1, C2]
constexpr double kInvalidHigh = 65535.0;  // clamped at or beyond 100 mm: no surface in range

// Frames of `dir` and its immediate subfolders matching `pattern` [C4].
std::vector<IndexedFile> ListBothLevels(const fs::path& dir, const std::regex& pattern) {
  std::vector<IndexedFile> all = ListIndexedFiles(dir, pattern);
  if (!all.empty()) return all;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (!e.is_directory()) continue;
    auto sub = ListIndexedFiles(e.path(), pattern);
    if (!sub.empty()) {
      if (!all.empty()) {
        throw Error(Str(dir.string(), ": frames in several subfolders (",
                        all[0].path.parent_path().string(), ", ", e.path().string(), ")"));
      }
      all = std::move(sub);
    }
  }
  return all;
}

// pose.txt [C1, C3]: 16 comma-separated values a line, column-major, mm.
std::vector<geometry::Pose3> ReadPoses(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw Error(Str(path.string(), ": cannot open"));
  std::vector<geometry::Pose3> poses;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    for (char& ch : line) {
      if (ch == ',' || ch == '\t') ch = ' ';
    }
    std::istringstream s(line);
    std::vector<double> v;
    double x;
    while (s >> x) v.push_back(x);
    if (!s.eof()) throw Error(Str(path.string(), ":", line_no, ": not a number"));
    if (v.empty()) continue;
    if (v.size() != 16) {
      throw Error(Str(path.string(), ":", line_no, ": expected 16 values, found ", v.size()));
    }
    Eigen::Matrix4d T;
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) T(r, c) = v[4 * c + r];
    if (!T.allFinite() ||
        (T.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-6) {
      throw Error(Str(path.string(), ":", line_no,
                      ": read column-major, the last row is not 0 0 0 1 (values 4, 8, 12 must "
                      "be 0 and value 16 must be 1)"));
    }
    const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
    if ((R * R.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-3) {
      throw Error(Str(path.string(), ":", line_no, ": the rotation block is not orthonormal"));
    }
    poses.push_back(
        geometry::MakePose(geometry::ProjectToSO3(R), T.topRightCorner<3, 1>() * kMetresPerMm));
  }
  return poses;
}

}  // namespace

namespace {

// C3VDv2's camera_intrinsics.txt: `key = value` lines [C2].
std::map<std::string, double> ReadKeyValues(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw Error(Str(path.string(), ": cannot open"));
  std::map<std::string, double> kv;
  std::string line;
  int line_no = 0;
  const std::regex key_value("\\s*([A-Za-z0-9_]+)\\s*[=:]\\s*(\\S+)\\s*");
  while (std::getline(in, line)) {
    ++line_no;
    for (char comment : {';', '#'}) {
      if (const auto p = line.find(comment); p != std::string::npos) line.resize(p);
    }
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    std::smatch m;
    if (!std::regex_match(line, m, key_value)) {
      throw Error(Str(path.string(), ":", line_no, ": expected `key = value`"));
    }
    char* end = nullptr;
    const std::string value = m[2].str();
    const double v = std::strtod(value.c_str(), &end);
    if (*end != '\0' || !std::isfinite(v)) {
      throw Error(Str(path.string(), ":", line_no, ": '", value, "' is not a number"));
    }
    kv[m[1].str()] = v;
  }
  return kv;
}

// The first release's cfhq190l_omnidirectional_values.txt [C5]: the numbers only, in the order
// that cfhq190l_omnidirectional_format.txt (beside it, when present) names, else in the
// documented order `width height cx cy a0 a2 a3 a4 e f g`. The stretch [[e, f], [g, 1]] of this
// file carries the same three numbers as C3VDv2's c, d, e (in that order [C5]); cx, cy are
// `origin`-based (1 = MATLAB's first pixel) and are shifted to 0-based pixel centres.
std::map<std::string, double> ReadPositionalValues(const fs::path& path, double origin,
                                                   std::string* layout) {
  const std::vector<double> values = ReadNumbers(path);
  std::vector<std::string> names = {"width", "height", "cx", "cy", "a0", "a2",
                                    "a3",    "a4",     "e",  "f",  "g"};
  std::string names_from = "the documented order";
  std::string format_name = path.filename().string();
  if (const auto p = format_name.rfind("_values"); p != std::string::npos) {
    format_name.replace(p, 7, "_format");
    const fs::path format = path.parent_path() / format_name;
    if (format != path && fs::is_regular_file(format)) {
      std::ifstream in(format);
      std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      for (char& ch : text) {
        if (ch == ',' || ch == ';' || ch == '\t' || ch == '\r' || ch == '\n') ch = ' ';
      }
      std::istringstream tokens(text);
      std::vector<std::string> read;
      for (std::string t; tokens >> t;) {
        for (char& ch : t) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
        read.push_back(t);
      }
      if (read.size() != values.size()) {
        throw Error(Str(format.string(), ": names ", read.size(), " values, ", path.string(),
                        " has ", values.size()));
      }
      names = read;
      names_from = format.filename().string();
    }
  }
  if (values.size() != names.size()) {
    throw Error(Str(path.string(), ": expected ", names.size(),
                    " numbers (width height cx cy a0 a2 a3 a4 e f g), found ", values.size()));
  }
  std::map<std::string, double> raw;
  for (size_t i = 0; i < names.size(); ++i) raw[names[i]] = values[i];
  const bool efg = raw.count("f") || raw.count("g");
  std::map<std::string, double> kv;
  for (const auto& [name, v] : raw) {
    static const std::set<std::string> known = {"width", "height", "cx", "cy", "a0", "a1", "a2",
                                                "a3",    "a4",     "c",  "d",  "e",  "f",  "g"};
    if (!known.count(name)) throw Error(Str(path.string(), ": unknown value name '", name, "'"));
    std::string key = name;
    if (efg && name == "e") key = "c";
    if (efg && name == "f") key = "d";
    if (efg && name == "g") key = "e";
    kv[key] = v;
  }
  for (const char* k : {"cx", "cy"}) {
    if (kv.count(k)) kv[k] -= origin;
  }
  *layout = Str("positional values (names from ", names_from, ")",
                efg ? ", stretch e f g read as C3VDv2's c d e" : "", ", cx and cy ",
                origin == 0 ? "0-based as stored" : Str("shifted by -", origin, " to 0-based"));
  return kv;
}

// Whether the file holds positional numbers (the first release) rather than `key = value` lines.
bool IsPositional(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw Error(Str(path.string(), ": cannot open"));
  for (std::string line; std::getline(in, line);) {
    for (char comment : {';', '#'}) {
      if (const auto p = line.find(comment); p != std::string::npos) line.resize(p);
    }
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    return line.find('=') == std::string::npos && line.find(':') == std::string::npos;
  }
  return false;
}

}  // namespace

OmniIntrinsics ReadOmniIntrinsics(const fs::path& path, double values_origin) {
  std::string layout = "key = value lines";
  const std::map<std::string, double> kv =
      IsPositional(path) ? ReadPositionalValues(path, values_origin, &layout) : ReadKeyValues(path);
  auto get = [&](const char* key, std::optional<double> fallback = std::nullopt) {
    const auto it = kv.find(key);
    if (it != kv.end()) return it->second;
    if (fallback) return *fallback;
    throw Error(Str(path.string(), ": no `", key, " = ...` line"));
  };
  OmniIntrinsics o;
  o.width = static_cast<int>(get("width"));
  o.height = static_cast<int>(get("height"));
  o.cx = get("cx");
  o.cy = get("cy");
  o.a0 = get("a0");
  o.a1 = get("a1", 0.0);
  o.a2 = get("a2", 0.0);
  o.a3 = get("a3", 0.0);
  o.a4 = get("a4", 0.0);
  o.c = get("c", 1.0);
  o.d = get("d", 0.0);
  o.e = get("e", 0.0);
  o.layout = layout;
  if (o.width <= 0 || o.height <= 0 || !(o.a0 > 0) || !(o.c > 0)) {
    throw Error(Str(path.string(), ": need width, height > 0, a0 > 0 and c > 0"));
  }
  return o;
}

io::Intrinsics PinholeApproximation(const OmniIntrinsics& o) {
  // Near the principal point rho -> 0 and the ray is (u'', v'', a0): u'' = a0 X / Z. The pixel
  // is (c u'' + e v'' + cx, d u'' + v'' + cy) [C2], so to first order fx = c a0, fy = a0; the
  // off-diagonal terms (e a0, d a0: ~0.1 px per 1000 px here) and the a2..a4 terms are dropped.
  io::Intrinsics intr;
  intr.width = o.width;
  intr.height = o.height;
  intr.fx = o.c * o.a0;
  intr.fy = o.a0;
  intr.cx = o.cx;
  intr.cy = o.cy;
  return intr;
}

std::optional<Eigen::Vector2d> OmniProject(const OmniIntrinsics& o, const Eigen::Vector3d& X) {
  const double r = std::hypot(X.x(), X.y());
  if (r < 1e-12) {
    if (X.z() <= 0) return std::nullopt;
    return Eigen::Vector2d(o.cx, o.cy);
  }
  const double m = X.z() / r;
  // g(rho) = a0 + a1 rho + a2 rho^2 + a3 rho^3 + a4 rho^4 - m rho; g(0) = a0 > 0. Bracket the
  // first sign change by stepping out, then bisect (robust for any coefficient signs).
  auto g = [&](double rho) {
    return o.a0 + rho * (o.a1 - m + rho * (o.a2 + rho * (o.a3 + rho * o.a4)));
  };
  const double max_rho = 4.0 * std::hypot(o.width, o.height);  // far outside any image
  const double step = 0.5;
  double lo = 0, hi = step;
  while (g(hi) > 0) {
    lo = hi;
    hi += step;
    if (hi > max_rho) return std::nullopt;
  }
  for (int i = 0; i < 60; ++i) {
    const double mid = 0.5 * (lo + hi);
    (g(mid) > 0 ? lo : hi) = mid;
  }
  const double rho = 0.5 * (lo + hi);
  const double u = X.x() / r * rho, v = X.y() / r * rho;
  // Stretch matrix as the renderer applies it: glm::mat2(c, d, e, 1) is column-major, i.e.
  // [[c, e], [d, 1]] [C2].
  return Eigen::Vector2d(o.c * u + o.e * v + o.cx, o.d * u + v + o.cy);
}

void C3vdOptions::Visit(OptionVisitor& v) {
  v.Field("intrinsics_file", intrinsics_file,
          "The calibration file: C3VDv2's camera_intrinsics.txt (Scaramuzza model).\n"
          "Empty = searched in the sequence folder and up to two levels above.");
  v.Field("pinhole", pinhole, "[fx, fy, cx, cy]: use these instead of the calibration file.");
  v.Field("undistort", undistort,
          "Resample colour and depth through the fisheye model to an exact pinhole camera (fx = "
          "fy = a0 * undistort_focal_scale, centred, same size); off = original images with the "
          "pinhole of the image centre (fx = c a0, fy = a0), wrong by tens of pixels off-centre.");
  v.Field("undistort_focal_scale", undistort_focal_scale,
          "Focal length of the undistorted pinhole camera in units of a0 (> 1 zooms in).");
  v.Field("values_origin", values_origin,
          "First-release positional calibration (cfhq190l_omnidirectional_values.txt): the pixel\n"
          "index of the first pixel in its cx, cy, which are shifted to 0-based pixel centres.\n"
          "1 = Scaramuzza's MATLAB toolbox (C3VD's own loader uses them 1 less); 0 = as stored.");
  v.Enum("stretch", stretch, kStretchNames,
         "Order of the stretch matrix, which the release leaves ambiguous.\n"
         "renderer = [[c, e], [d, 1]] as C3VD's renderer applies it (glm::mat2(c, d, e, 1),\n"
         "column-major); loader = [[c, d], [e, 1]] as C3VD's Python loader and the peers that\n"
         "read the values file apply it (up to 4 px apart at the edges of a 1350x1080 frame).");
  v.Field("fps", fps, "Frame rate for timestamps (pose.txt carries none).");
  v.Field("depth_unit_m", depth_unit_m,
          "Metres per unit of the written depth PNGs.\n"
          "0.1/65535 makes each written value the stored uint16 one, so the depth is kept exactly\n"
          "(C3VD stores 0-100 mm as 0-65535).");
}

void C3vdOptions::Check() const {
  CheckOption(pinhole.empty() || (pinhole.size() == 4 && pinhole[0] > 0 && pinhole[1] > 0),
              "pinhole", "must be empty or [fx, fy, cx, cy] with fx, fy > 0");
  CHECK_OPTION_GT(undistort_focal_scale, 0);
  CheckOption(values_origin == 0 || values_origin == 1, "values_origin", "must be 0 or 1");
  CHECK_OPTION_GT(fps, 0);
  CHECK_OPTION_GT(depth_unit_m, 0);
}

bool LooksLikeC3vd(const fs::path& dir) {
  if (!fs::is_regular_file(dir / "pose.txt")) return false;
  return !ListBothLevels(dir, std::regex("(\\d+)_color\\.png")).empty();
}

ConvertSummary ConvertC3vd(const fs::path& dir, const fs::path& out, const C3vdOptions& options,
                           const FrameSelection& selection) {
  if (!fs::is_directory(dir)) throw Error(Str(dir.string(), ": C3VD sequence folder not found"));
  ConvertSummary summary;
  summary.kind = "c3vd";
  summary.input = dir;
  summary.output = out;

  const auto colors = ListBothLevels(dir, std::regex("(\\d+)_color\\.png"));
  if (colors.empty()) throw Error(Str(dir.string(), ": no NNNN_color.png frames"));
  std::map<long, fs::path> depth_by_index;
  for (const auto& f : ListBothLevels(dir, std::regex("(\\d+)_depth\\.tiff?")))
    depth_by_index[f.index] = f.path;
  const bool has_depth = !depth_by_index.empty();
  std::vector<geometry::Pose3> poses;
  if (fs::is_regular_file(dir / "pose.txt")) {
    poses = ReadPoses(dir / "pose.txt");
  } else {
    summary.Warn(Str((dir / "pose.txt").string(), ": missing; converting without poses"));
  }

  io::Intrinsics intr;
  std::string intr_source;
  std::optional<OmniIntrinsics> omni;  // set when the fisheye model is known
  if (!options.pinhole.empty()) {
    intr.fx = options.pinhole[0];
    intr.fy = options.pinhole[1];
    intr.cx = options.pinhole[2];
    intr.cy = options.pinhole[3];
    intr_source = "c3vd.pinhole";
  } else {
    std::vector<fs::path> candidates;
    if (!options.intrinsics_file.empty()) {
      candidates.push_back(options.intrinsics_file);
    } else {
      const fs::path first_release =
          fs::path("cfhq190l_omnidirectional_params") / "cfhq190l_omnidirectional_values.txt";
      fs::path up = dir;
      for (int level = 0; level < 3 && !up.empty(); ++level, up = up.parent_path()) {
        candidates.push_back(up / "camera_intrinsics.txt");
        candidates.push_back(up / "calibration" / first_release);
        candidates.push_back(up / first_release);
      }
    }
    const auto file = FirstExisting(candidates);
    if (!file) {
      std::string tried;
      for (const auto& c : candidates) tried += "\n  " + c.string();
      throw Error(Str(dir.string(),
                      ": no camera_intrinsics.txt or cfhq190l_omnidirectional_values.txt (C3VD's "
                      "fisheye calibration); set "
                      "c3vd.intrinsics_file=FILE or c3vd.pinhole=[fx,fy,cx,cy]. Tried:",
                      tried));
    }
    OmniIntrinsics o = ReadOmniIntrinsics(*file, options.values_origin);
    // The loader's order is the renderer's with d and e exchanged; OmniProject applies the
    // renderer's.
    const bool loader_stretch = options.stretch == Stretch::kLoader;
    if (loader_stretch) std::swap(o.d, o.e);
    o.layout += loader_stretch
                    ? "; stretch [[c, d], [e, 1]] (c3vd.stretch: loader, C3VD's Python loader)"
                    : "; stretch [[c, e], [d, 1]] (c3vd.stretch: renderer, C3VD's renderer)";
    omni = o;
    if (options.undistort) {
      // The undistorted camera: same size, centred (pixel centres at integers), f = a0 * scale.
      intr.width = o.width;
      intr.height = o.height;
      intr.fx = intr.fy = o.a0 * options.undistort_focal_scale;
      intr.cx = (o.width - 1) / 2.0;
      intr.cy = (o.height - 1) / 2.0;
      intr_source = Str(file->string(), " (", o.layout,
                        "; fisheye model; images and depth resampled to a pinhole "
                        "camera with f = a0 x ",
                        options.undistort_focal_scale, ")");
    } else {
      intr = PinholeApproximation(o);
      intr_source = Str(file->string(), " (", o.layout,
                        "; pinhole approximation of the fisheye model at the "
                        "image centre: fx = c a0, fy = a0; images not undistorted)");
    }
  }

  const std::string first_name = fs::relative(colors.front().path, dir).string();
  const cv::Mat first = io::ReadColorImage(colors.front().path, first_name);
  if (intr.width > 0 && (intr.width != first.cols || intr.height != first.rows)) {
    throw Error(Str(first_name, ": image is ", first.cols, "x", first.rows, ", the calibration ",
                    intr_source, " is for ", intr.width, "x", intr.height));
  }
  intr.width = first.cols;
  intr.height = first.rows;
  intr.fps = options.fps;
  intr.depth_unit_m = options.depth_unit_m;

  // Undistortion maps: output pinhole pixel -> fisheye pixel.
  cv::Mat map_x, map_y;
  const bool undistort = omni && options.undistort;
  if (undistort) {
    map_x.create(intr.height, intr.width, CV_32FC1);
    map_y.create(intr.height, intr.width, CV_32FC1);
    for (int v = 0; v < intr.height; ++v) {
      for (int u = 0; u < intr.width; ++u) {
        const Eigen::Vector3d ray((u - intr.cx) / intr.fx, (v - intr.cy) / intr.fy, 1.0);
        const auto px = OmniProject(*omni, ray);
        map_x.at<float>(v, u) = px ? static_cast<float>(px->x()) : -1.0f;
        map_y.at<float>(v, u) = px ? static_cast<float>(px->y()) : -1.0f;
      }
    }
  }

  io::SequenceWriter writer(out, intr);
  for (size_t i = 0; i < colors.size() && !selection.Done(writer.size()); ++i) {
    if (!selection.Take(i, writer.size())) continue;
    const long index = colors[i].index;
    const std::string name = fs::relative(colors[i].path, dir).string();
    cv::Mat bgr = i == 0 ? first : io::ReadColorImage(colors[i].path, name);
    if (bgr.size() != first.size()) throw Error(Str(name, ": size differs from ", first_name));
    cv::Mat depth;
    if (has_depth) {
      const auto it = depth_by_index.find(index);
      if (it == depth_by_index.end())
        throw Error(Str(name, ": no ", index, "_depth.tiff beside it"));
      const std::string dname = fs::relative(it->second, dir).string();
      const cv::Mat stored = cv::imread(it->second.string(), cv::IMREAD_UNCHANGED);
      if (stored.empty()) throw Error(Str(dname, ": cannot read the depth image"));
      if (stored.type() != CV_16UC1)
        throw Error(Str(dname, ": expected a single-channel uint16 TIFF"));
      if (stored.size() != bgr.size()) throw Error(Str(dname, ": depth size differs from ", name));
      // mm = v * 100 / 65535 [C1, C2]; 0 (no hit) and 65535 (clamped at 100 mm) are invalid.
      depth = ScaleDepth(stored, kDepthRangeMm / kDepthLevels * kMetresPerMm, 1, kInvalidHigh - 1);
      // z-depth does not change with the pixel a point is seen at (same centre and axes), so
      // the pinhole view takes the nearest fisheye sample; invalid stays 0.
      if (undistort) {
        cv::Mat resampled;
        cv::remap(depth, resampled, map_x, map_y, cv::INTER_NEAREST, cv::BORDER_CONSTANT, 0);
        depth = resampled;
      }
    }
    if (undistort) {
      cv::Mat resampled;  // remap cannot work in place
      cv::remap(bgr, resampled, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_CONSTANT, 0);
      bgr = resampled;
    }
    std::optional<geometry::Pose3> pose;
    if (!poses.empty()) {
      if (index < 0 || static_cast<size_t>(index) >= poses.size()) {
        throw Error(
            Str(name, ": frame ", index, " has no line in pose.txt (", poses.size(), " lines)"));
      }
      pose = poses[static_cast<size_t>(index)];
    }
    writer.Add(bgr, depth, static_cast<double>(index) / options.fps, pose);
    summary.has_depth = !depth.empty();
    summary.has_poses = pose.has_value();
  }
  writer.Finish();
  if (!poses.empty() && poses.size() != colors.size()) {
    summary.Warn(Str((dir / "pose.txt").string(), ": ", poses.size(), " poses for ", colors.size(),
                     " frames"));
  }
  summary.frames = writer.size();
  summary.intrinsics = intr;
  summary.conventions = {
      "frames: NNNN_color.png paired with NNNN_depth.tiff by number (padded or not)",
      "depth: uint16 v -> v * 100 / 65535 mm -> metres; 0 and 65535 (clamped at 100 mm) invalid; "
      "z-depth",
      "poses: pose.txt line k = frame k, 16 values column-major (T(r,c) = v[4c+r]), "
      "camera-to-world, translation mm -> m; camera axes as OpenCV's",
      "intrinsics: " + intr_source,
      Str("timestamps: frame number / ", options.fps, " fps"),
  };
  summary.uncertain = {
      undistort
          ? "undistorted: the pinhole view keeps the fisheye image's central field of view "
            "only; depth is resampled by nearest neighbour"
          : "the camera is a fisheye (Scaramuzza model): the pinhole intrinsics are exact only "
            "near the image centre (about 1 px off at 100 px, 26 px at 300 px from the "
            "centre of a 1350x1080 C3VD frame)",
      "the frame rate is not part of the release",
  };
  return summary;
}

}  // namespace bodyslam::datasets
