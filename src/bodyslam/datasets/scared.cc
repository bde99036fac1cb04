// SCARED keyframe folders. Sources for every convention below:
//  [S1] M. Allan et al., "Stereo Correspondence and Reconstruction of Endoscopic Data Challenge",
//       arXiv:2101.01133 (the challenge paper; data layout and units, mm).
//  [S2] D. Psychogyios, scared_toolkit (github.com/dimitrisPs/scared_toolkit): scaredtk/io.py
//       (Img3dTarLoader, StereoVideoCapture, load_pose_sequence), scaredtk/calibrator.py (M1/K1
//       keys), scripts/generate_sequence_dataset.py (how camera-pose is applied).
//
// Layout [S1, S2 README]:
//   keyframe_M/endoscope_calibration.yaml   OpenCV FileStorage: M1 D1 M2 D2 R T (some use K1/K2)
//   keyframe_M/Left_Image.png, left_depth_map.tiff   the keyframe (3-channel float XYZ, NaN =
//   unknown) keyframe_M/data/rgb.mp4                 left over right, stacked vertically
//   (1280x2048) keyframe_M/data/frame_data.tar.gz       frame_dataNNNNNN.json: "camera-pose",
//   "camera-calibration" keyframe_M/data/scene_points.tar.gz     scene_pointsNNNNNN.tiff, XYZ
//   stacked like the video
#include "bodyslam/datasets/scared.h"

#include <cmath>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/persistence.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <regex>

#include "bodyslam/core/error.h"
#include "bodyslam/core/file_util.h"
#include "bodyslam/core/log.h"
#include "bodyslam/datasets/archive.h"
#include "bodyslam/geometry/pose.h"
#include "bodyslam/geometry/rotation.h"
#include "bodyslam/io/image_io.h"
#include "bodyslam/io/video.h"

namespace bodyslam::datasets {

namespace fs = std::filesystem;

namespace {

// SCARED lengths are millimetres [S1].
constexpr double kMetresPerMm = 1e-3;

struct StereoCalibration {
  cv::Mat K1, D1, K2, D2, R, T;  // CV_64F; T in mm
  std::string source;            // file the values came from
  std::string k1_key, d1_key;    // the names the left intrinsics and distortion were read under
};

cv::Mat ReadNode(const cv::FileStorage& fs, std::initializer_list<const char*> keys,
                 std::string* found = nullptr) {
  for (const char* key : keys) {
    cv::Mat m;
    const cv::FileNode node = fs[key];
    if (!node.empty()) node >> m;
    if (!m.empty()) {
      m.convertTo(m, CV_64F);
      if (found) *found = key;
      return m;
    }
  }
  return cv::Mat();
}

// endoscope_calibration.yaml: intrinsics under M1/M2 in most keyframes, K1/K2 in some [S2
// calibrator.py, which tries K1 then M1].
std::optional<StereoCalibration> ReadCalibrationYaml(const fs::path& path) {
  if (!fs::is_regular_file(path)) return std::nullopt;
  StereoCalibration c;
  try {
    cv::FileStorage fs(path.string(), cv::FileStorage::READ);
    if (!fs.isOpened()) throw Error(Str(path.string(), ": cannot open"));
    c.K1 = ReadNode(fs, {"M1", "K1"}, &c.k1_key);
    c.D1 = ReadNode(fs, {"D1"}, &c.d1_key);
    c.K2 = ReadNode(fs, {"M2", "K2"});
    c.D2 = ReadNode(fs, {"D2"});
    c.R = ReadNode(fs, {"R"});
    c.T = ReadNode(fs, {"T"});
  } catch (const cv::Exception& e) {
    throw Error(Str(path.string(), ": not an OpenCV FileStorage file: ", e.what()));
  }
  if (c.K1.rows != 3 || c.K1.cols != 3) {
    throw Error(Str(path.string(), ": no 3x3 left camera matrix (node M1 or K1)"));
  }
  c.source = path.filename().string();
  return c;
}

cv::Mat JsonMatrix(const nlohmann::json& j, const std::string& where) {
  if (!j.is_array() || j.empty()) throw Error(Str(where, ": expected a matrix (array of rows)"));
  std::vector<std::vector<double>> rows;
  if (j[0].is_array()) {
    rows = j.get<std::vector<std::vector<double>>>();
  } else {
    rows.push_back(j.get<std::vector<double>>());
  }
  cv::Mat m(static_cast<int>(rows.size()), static_cast<int>(rows[0].size()), CV_64F);
  for (int r = 0; r < m.rows; ++r) {
    if (rows[r].size() != static_cast<size_t>(m.cols)) throw Error(Str(where, ": ragged matrix"));
    for (int c = 0; c < m.cols; ++c) m.at<double>(r, c) = rows[r][c];
  }
  return m;
}

// macOS tar adds AppleDouble companions (`._name`) that carry the same frame number.
bool IsAppleDouble(const std::string& entry) {
  return fs::path(entry).filename().string().rfind("._", 0) == 0;
}

struct FrameData {
  geometry::Pose3 cam_from_keyframe;  // "camera-pose", mm
  nlohmann::json calibration;         // "camera-calibration"
  std::string where;                  // archive:entry or file
};

// One frame_dataNNNNNN.json: "camera-pose" (4x4, mm) and "camera-calibration" [S2].
FrameData ParseFrameData(const std::string& bytes, const std::string& where) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(bytes);
  } catch (const nlohmann::json::exception& e) {
    throw Error(Str(where, ": invalid JSON: ", e.what()));
  }
  if (!j.contains("camera-pose")) throw Error(Str(where, ": no \"camera-pose\""));
  cv::Mat T;
  try {
    T = JsonMatrix(j["camera-pose"], where + " camera-pose");
  } catch (const nlohmann::json::exception& e) {
    throw Error(Str(where, ": camera-pose: ", e.what()));
  }
  if (T.rows != 4 || T.cols != 4) throw Error(Str(where, ": camera-pose is not 4x4"));
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) R(r, c) = T.at<double>(r, c);
    t(r) = T.at<double>(r, 3);
  }
  if (!R.allFinite() || !t.allFinite()) throw Error(Str(where, ": camera-pose is not finite"));
  FrameData fd;
  // The stored rotations are orthonormal to ~1e-6 only; project them onto SO(3).
  fd.cam_from_keyframe = geometry::MakePose(geometry::ProjectToSO3(R), t);
  if (j.contains("camera-calibration")) fd.calibration = j["camera-calibration"];
  fd.where = where;
  return fd;
}

// frame_data.tar.gz: one JSON per frame, the frame number in its name [S2 load_pose_sequence].
std::map<long, FrameData> ReadFrameDataArchive(const fs::path& archive) {
  std::map<long, FrameData> frames;
  ArchiveReader reader(archive);
  while (reader.Next()) {
    const std::string where = Str(archive.string(), ":", reader.name());
    if (fs::path(reader.name()).extension() != ".json" || IsAppleDouble(reader.name())) continue;
    const auto index = TrailingNumber(fs::path(reader.name()).stem().string());
    if (!index) throw Error(Str(where, ": no frame number in the entry name"));
    frames[*index] = ParseFrameData(reader.ReadData(), where);
  }
  return frames;
}

// The same files extracted into a folder (frame_data/frame_dataNNNNNN.json).
std::map<long, FrameData> ReadFrameDataFolder(const fs::path& dir) {
  std::map<long, FrameData> frames;
  for (const auto& f : ListIndexedFiles(dir, std::regex("frame_data(\\d+)\\.json"))) {
    frames[f.index] = ParseFrameData(ReadFileToString(f.path), f.path.string());
  }
  if (frames.empty()) throw Error(Str(dir.string(), ": no frame_dataNNNNNN.json files"));
  return frames;
}

// The same values from a frame's "camera-calibration" {KL, DL, KR, DR, R, T} [S2 README].
StereoCalibration CalibrationFromJson(const nlohmann::json& c, const std::string& where) {
  StereoCalibration s;
  try {
    s.K1 = JsonMatrix(c.at("KL"), where + " KL");
    s.k1_key = "camera-calibration KL";
    if (c.contains("DL")) {
      s.D1 = JsonMatrix(c["DL"], where + " DL");
      s.d1_key = "DL";
    }
    if (c.contains("KR")) s.K2 = JsonMatrix(c["KR"], where + " KR");
    if (c.contains("DR")) s.D2 = JsonMatrix(c["DR"], where + " DR");
    if (c.contains("R")) s.R = JsonMatrix(c["R"], where + " R");
    if (c.contains("T")) s.T = JsonMatrix(c["T"], where + " T");
  } catch (const nlohmann::json::exception& e) {
    throw Error(Str(where, ": camera-calibration: ", e.what()));
  }
  if (s.K1.rows != 3 || s.K1.cols != 3) throw Error(Str(where, ": KL is not 3x3"));
  s.source = where;
  return s;
}

// Sequential reader of scene_points.tar.gz: entries are requested in increasing frame order;
// an entry met before its turn (an unsorted archive) is kept until requested.
class ScenePointStream {
 public:
  explicit ScenePointStream(const fs::path& path) : reader_(path) {}
  // The raw .tiff bytes of frame `index`, or nullopt when the archive has none.
  std::optional<std::string> Get(long index) {
    pending_.erase(pending_.begin(), pending_.lower_bound(index));
    if (auto it = pending_.find(index); it != pending_.end()) {
      std::string bytes = std::move(it->second);
      pending_.erase(it);
      return bytes;
    }
    while (!finished_ && reader_.Next()) {
      const fs::path entry(reader_.name());
      if (IsAppleDouble(reader_.name()) ||
          (entry.extension() != ".tiff" && entry.extension() != ".tif")) {
        continue;
      }
      const auto n = TrailingNumber(entry.stem().string());
      if (!n || *n < index) continue;
      if (*n == index) {
        name_ = reader_.name();
        return reader_.ReadData();
      }
      pending_[*n] = reader_.ReadData();
    }
    finished_ = true;
    return std::nullopt;
  }
  std::string Where(long index) const {
    return Str(reader_.path().string(), ":",
               name_.empty() ? Str("scene_points", index, ".tiff") : name_);
  }

 private:
  ArchiveReader reader_;
  std::map<long, std::string> pending_;
  bool finished_ = false;
  std::string name_;
};

struct Rectification {
  cv::Mat R1, P1, map1, map2;
};

// Depth (m) of the left view from a 3-channel float point image (mm, in the unrectified left
// camera; NaN or Z <= 0 = unknown [S2 load_img3d: "items with z=0 are clearly unknown"]).
// A point image twice the view's height holds left over right like the video [S2]; its top half
// is the left view. With `rect`, points are rotated by R1 and projected with P1 (nearest pixel,
// nearest point wins).
cv::Mat PointsToDepth(cv::Mat points, const cv::Size& size, const Rectification* rect,
                      const std::string& where) {
  if (points.type() != CV_32FC3 && points.type() != CV_64FC3) {
    throw Error(Str(where, ": expected a 3-channel float point image (X, Y, Z in mm)"));
  }
  points.convertTo(points, CV_32FC3);
  // OpenCV returns a 3-sample TIFF in reverse sample order (as for BGR colour); the file stores
  // X, Y, Z, so swap back to X, Y, Z.
  cv::cvtColor(points, points, cv::COLOR_BGR2RGB);
  if (points.cols != size.width || (points.rows != size.height && points.rows != 2 * size.height)) {
    throw Error(Str(where, ": point image is ", points.cols, "x", points.rows, ", expected ",
                    size.width, "x", size.height, " (left view) or ", size.width, "x",
                    2 * size.height, " (left over right)"));
  }
  const cv::Mat left = points.rowRange(0, size.height);
  cv::Mat depth(size, CV_32FC1, cv::Scalar(0));
  Eigen::Matrix3d R1 = Eigen::Matrix3d::Identity();
  double fx = 0, fy = 0, cx = 0, cy = 0;
  if (rect) {
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) R1(r, c) = rect->R1.at<double>(r, c);
    fx = rect->P1.at<double>(0, 0);
    fy = rect->P1.at<double>(1, 1);
    cx = rect->P1.at<double>(0, 2);
    cy = rect->P1.at<double>(1, 2);
  }
  for (int v = 0; v < size.height; ++v) {
    const cv::Vec3f* row = left.ptr<cv::Vec3f>(v);
    for (int u = 0; u < size.width; ++u) {
      const cv::Vec3f p = row[u];
      if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2]) || p[2] <= 0)
        continue;
      if (!rect) {
        depth.at<float>(v, u) = static_cast<float>(p[2] * kMetresPerMm);
        continue;
      }
      const Eigen::Vector3d q = R1 * Eigen::Vector3d(p[0], p[1], p[2]);
      if (q.z() <= 0) continue;
      const long ur = std::lround(fx * q.x() / q.z() + cx);
      const long vr = std::lround(fy * q.y() / q.z() + cy);
      if (ur < 0 || vr < 0 || ur >= size.width || vr >= size.height) continue;
      float& d = depth.at<float>(static_cast<int>(vr), static_cast<int>(ur));
      const float z = static_cast<float>(q.z() * kMetresPerMm);
      if (d == 0 || z < d) d = z;
    }
  }
  return depth;
}

std::optional<fs::path> FirstDirectory(const std::vector<fs::path>& candidates) {
  for (const auto& p : candidates) {
    if (fs::is_directory(p)) return p;
  }
  return std::nullopt;
}

std::vector<double> DistortionVector(const cv::Mat& D) {
  std::vector<double> d;
  if (D.empty()) return d;
  cv::Mat flat = D.reshape(1, 1);
  for (int i = 0; i < flat.cols; ++i) d.push_back(flat.at<double>(0, i));
  bool all_zero = true;
  for (double x : d) all_zero = all_zero && x == 0.0;
  if (all_zero) d.clear();
  return d;
}

}  // namespace

void ScaredOptions::Visit(OptionVisitor& v) {
  v.Field("depth_unit_m", depth_unit_m,
          "Metres per unit of the written 16-bit depth PNGs (1e-5 = 0.01 mm, up to 655 mm).");
  v.Field("rectify", rectify,
          "Stereo-rectify the left view (cv::stereoRectify on M1 D1 M2 D2 R T).\n"
          "Images remapped, depth re-projected into the rectified camera, poses rotated into it,\n"
          "intrinsics from P1. Off = the original (distorted) left view with its distortion in\n"
          "intrinsics.yaml.");
  v.Field("rectify_alpha", rectify_alpha,
          "cv::stereoRectify alpha (-1 = OpenCV's default scaling).");
  v.Field("fps", fps, "Frame rate for timestamps; 0 = the video's.");
}

void ScaredOptions::Check() const {
  CHECK_OPTION_GT(depth_unit_m, 0);
  CheckOption(rectify_alpha == -1 || (rectify_alpha >= 0 && rectify_alpha <= 1), "rectify_alpha",
              "must be -1 or in [0, 1]");
  CHECK_OPTION_GE(fps, 0);
}

bool LooksLikeScared(const fs::path& dir) {
  return fs::is_regular_file(dir / "endoscope_calibration.yaml") ||
         fs::is_regular_file(dir / "data" / "frame_data.tar.gz") ||
         fs::is_directory(dir / "data" / "frame_data") ||
         fs::is_regular_file(dir / "Left_Image.png");
}

ConvertSummary ConvertScared(const fs::path& dir, const fs::path& out, const ScaredOptions& options,
                             const FrameSelection& selection) {
  if (!fs::is_directory(dir)) throw Error(Str(dir.string(), ": SCARED keyframe folder not found"));
  ConvertSummary summary;
  summary.kind = "scared";
  summary.input = dir;
  summary.output = out;

  const fs::path video_path = dir / "data" / "rgb.mp4";
  const fs::path frame_data_path = dir / "data" / "frame_data.tar.gz";
  const fs::path points_path = dir / "data" / "scene_points.tar.gz";
  const bool has_video = fs::is_regular_file(video_path);

  // Frame data: the released archive, or the same JSON files already extracted into
  // data/frame_data/ (or frame_data/ beside the keyframe's files).
  std::map<long, FrameData> frame_data;
  fs::path frame_data_source;
  if (fs::is_regular_file(frame_data_path)) {
    frame_data = ReadFrameDataArchive(frame_data_path);
    frame_data_source = frame_data_path;
  } else if (const auto folder =
                 FirstDirectory({dir / "data" / "frame_data", dir / "frame_data"})) {
    frame_data = ReadFrameDataFolder(*folder);
    frame_data_source = *folder;
  }

  std::optional<StereoCalibration> calib = ReadCalibrationYaml(dir / "endoscope_calibration.yaml");
  if (!calib) {
    for (const auto& [index, fd] : frame_data) {
      if (fd.calibration.is_null()) continue;
      calib = CalibrationFromJson(fd.calibration, fd.where);
      summary.Warn(Str(dir.string(),
                       ": no endoscope_calibration.yaml; the calibration is the "
                       "\"camera-calibration\" of ",
                       fd.where));
      break;
    }
  }
  if (!calib) {
    throw Error(Str(dir.string(),
                    ": no calibration: endoscope_calibration.yaml is missing and no "
                    "frame_data JSON (data/frame_data.tar.gz, data/frame_data/) carries "
                    "\"camera-calibration\""));
  }

  // The left view's size: the video's top half, or the keyframe image.
  std::unique_ptr<io::VideoReader> video;
  cv::Mat keyframe_bgr;
  cv::Size size;
  if (has_video) {
    video = std::make_unique<io::VideoReader>(video_path);
    if (video->height() % 2 != 0) {
      throw Error(Str(video_path.string(), ": height ", video->height(),
                      " is odd; expected the left and right views stacked vertically"));
    }
    size = cv::Size(video->width(), video->height() / 2);
  } else {
    keyframe_bgr = io::ReadColorImage(dir / "Left_Image.png", "Left_Image.png");
    size = keyframe_bgr.size();
  }

  std::unique_ptr<Rectification> rect;
  if (options.rectify) {
    if (calib->K2.empty() || calib->R.empty() || calib->T.empty()) {
      throw Error(Str(calib->source, ": rectification needs M2 (K2), R and T"));
    }
    rect = std::make_unique<Rectification>();
    cv::Mat R2, P2, Q;
    cv::Mat D1 = calib->D1.empty() ? cv::Mat::zeros(1, 5, CV_64F) : calib->D1;
    cv::Mat D2 = calib->D2.empty() ? cv::Mat::zeros(1, 5, CV_64F) : calib->D2;
    cv::stereoRectify(calib->K1, D1, calib->K2, D2, size, calib->R, calib->T.reshape(1, 3),
                      rect->R1, R2, rect->P1, P2, Q, cv::CALIB_ZERO_DISPARITY,
                      options.rectify_alpha);
    cv::initUndistortRectifyMap(calib->K1, D1, rect->R1, rect->P1, size, CV_32FC1, rect->map1,
                                rect->map2);
  }

  io::Intrinsics intr;
  intr.width = size.width;
  intr.height = size.height;
  const cv::Mat& K = rect ? rect->P1 : calib->K1;
  intr.fx = K.at<double>(0, 0);
  intr.fy = K.at<double>(1, 1);
  intr.cx = K.at<double>(0, 2);
  intr.cy = K.at<double>(1, 2);
  if (!rect) intr.distortion = DistortionVector(calib->D1);
  intr.depth_unit_m = options.depth_unit_m;
  intr.fps = options.fps > 0 ? options.fps : (video && video->fps() > 0 ? video->fps() : 30.0);
  if (!(options.fps > 0) && video && !(video->fps() > 0)) {
    summary.Warn(
        Str(video_path.string(), ": no frame rate in the container; timestamps at 30 fps"));
  }

  // Rectified camera <- unrectified left camera: p_rect = R1 p_cam.
  geometry::Pose3 cam_from_rect = geometry::Pose3::Identity();
  if (rect) {
    Eigen::Matrix3d R1;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) R1(r, c) = rect->R1.at<double>(r, c);
    cam_from_rect = geometry::MakePose(R1.transpose(), Eigen::Vector3d::Zero());
  }
  // "camera-pose" maps keyframe points into the current camera (scripts/
  // generate_sequence_dataset.py: transform_pts(keyframe_ptcloud, pose)), so it is
  // cam_from_keyframe; with the keyframe's camera as the world, world_from_cam = its inverse.
  auto world_from_cam = [&](const FrameData& fd) {
    geometry::Pose3 T = fd.cam_from_keyframe;
    T.translation() *= kMetresPerMm;
    return geometry::InversePose(T) * cam_from_rect;
  };

  io::SequenceWriter writer(out, intr);
  const double fps = intr.fps;
  if (has_video) {
    std::unique_ptr<ScenePointStream> points;
    if (fs::is_regular_file(points_path)) points = std::make_unique<ScenePointStream>(points_path);
    size_t n = static_cast<size_t>(video->frame_count());
    // Video frame i <-> entry number i + offset; the released archives number from 0 (offset
    // 0); an archive numbered from 1 is taken to start at the video's first frame.
    long offset = 0;
    if (!frame_data.empty()) {
      offset = frame_data.begin()->first;
      if (offset != 0) {
        summary.Warn(Str(frame_data_source.string(), ": entries are numbered from ", offset,
                         "; pairing entry ", offset, " (and scene points ", offset,
                         ") with the video's first frame"));
      }
      size_t contiguous = 0;
      while (frame_data.count(static_cast<long>(contiguous) + offset)) ++contiguous;
      if (contiguous != n) {
        summary.Warn(Str(frame_data_source.string(), ": ", contiguous, " consecutive poses, ",
                         video_path.string(), " has ", n, " frames; converting ",
                         std::min(n, contiguous)));
      }
      n = std::min(n, contiguous);
    }
    for (size_t i = 0; i < n && !selection.Done(writer.size()); ++i) {
      const cv::Mat stacked = video->Read(static_cast<int>(i));
      if (!selection.Take(i, writer.size())) continue;
      cv::Mat bgr = stacked.rowRange(0, size.height).clone();
      if (rect) {
        cv::Mat rectified;  // remap cannot work in place
        cv::remap(bgr, rectified, rect->map1, rect->map2, cv::INTER_LINEAR);
        bgr = rectified;
      }
      cv::Mat depth;
      if (points) {
        const long key = static_cast<long>(i) + offset;
        const auto bytes = points->Get(key);
        if (!bytes) {
          throw Error(Str(points_path.string(), ": no scene points for frame ", key,
                          " (every frame needs depth once one has it)"));
        }
        const std::string where = points->Where(key);
        depth = PointsToDepth(DecodeImageBytes(*bytes, cv::IMREAD_UNCHANGED, where), size,
                              rect.get(), where);
      }
      std::optional<geometry::Pose3> pose;
      if (!frame_data.empty()) pose = world_from_cam(frame_data.at(static_cast<long>(i) + offset));
      writer.Add(bgr, depth, static_cast<double>(i) / fps, pose);
      summary.has_depth = !depth.empty();
      summary.has_poses = pose.has_value();
    }
  } else {
    summary.Warn(Str(dir.string(), ": no data/rgb.mp4; converting the keyframe alone"));
    cv::Mat bgr = keyframe_bgr;
    if (rect) {
      cv::Mat rectified;
      cv::remap(bgr, rectified, rect->map1, rect->map2, cv::INTER_LINEAR);
      bgr = rectified;
    }
    cv::Mat depth;
    const fs::path depth_path = dir / "left_depth_map.tiff";
    if (fs::is_regular_file(depth_path)) {
      const cv::Mat points = cv::imread(depth_path.string(), cv::IMREAD_UNCHANGED);
      if (points.empty()) throw Error(Str(depth_path.string(), ": cannot read the point image"));
      depth = PointsToDepth(points, size, rect.get(), depth_path.string());
    }
    FrameData identity;
    identity.cam_from_keyframe = geometry::Pose3::Identity();
    writer.Add(bgr, depth, 0.0, world_from_cam(identity));
    summary.has_depth = !depth.empty();
    summary.has_poses = true;
  }
  writer.Finish();
  summary.frames = writer.size();
  summary.intrinsics = intr;

  const std::string d1 = calib->d1_key.empty() ? "no distortion" : calib->d1_key;
  summary.conventions = {
      "intrinsics: " + calib->source + " " + calib->k1_key +
          (calib->d1_key.empty() ? " (no distortion given)" : " and " + calib->d1_key) +
          ", the left camera" +
          (rect ? "; rectified: P1 of cv::stereoRectify(left K and distortion, right K and "
                  "distortion, R, T), no distortion"
                : "; distortion " + d1 + " kept in intrinsics.yaml (images not undistorted)"),
      has_video
          ? "rgb: data/rgb.mp4 rows 0..H-1 of each frame (left over right, stacked vertically)"
          : "no video: the keyframe alone (Left_Image.png)",
      summary.has_depth ? Str("depth: Z (3rd sample) of ",
                              has_video ? "data/scene_points.tar.gz scene_pointsNNNNNN.tiff"
                                        : "left_depth_map.tiff",
                              " rows 0..H-1, millimetres -> metres; NaN, Z <= 0 = unknown")
                        : Str("depth: none (no ",
                              has_video ? "data/scene_points.tar.gz" : "left_depth_map.tiff", ")"),
      !has_video ? "poses: the keyframe is the world (identity pose)"
      : frame_data.empty()
          ? "poses: none (no frame data)"
          : Str("poses: camera-pose of frame_dataNNNNNN.json in ", frame_data_source.string(),
                " maps keyframe points into the current camera (cam_from_keyframe, mm); world = "
                "the keyframe's left camera; world_from_cam = inverse(camera-pose), translation "
                "mm -> m; rotation projected onto SO(3)"),
      Str("timestamps: frame index / ", fps, " fps"),
  };
  if (rect) {
    summary.conventions.push_back(
        "rectified: images remapped with initUndistortRectifyMap(left K, distortion, R1, P1); "
        "depth = points "
        "rotated by R1 and projected with P1 (nearest pixel, nearest point); world_from_rect = "
        "world_from_cam * [R1^T | 0]");
  }
  summary.uncertain = {
      "the scene_points of interpolated frames come from the keyframe point cloud moved by the "
      "kinematic poses [scared_toolkit README]; they are not independent measurements",
  };
  return summary;
}

}  // namespace bodyslam::datasets
