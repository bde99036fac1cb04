// EndoSLAM (Ozyoruk et al. 2021): the ex-vivo camera trajectories
// `Cameras/{HighCam,LowCam,...}/<organ>/<Trajectory>/{Frames,Poses}` with poses in an .xlsx
// workbook, and the synthetic `UnityCam/<organ>/{Frames,Poses,Pixelwise Depths}` with a poses
// CSV in Unity's left-handed frame. Conventions in endoslam.cc.
#pragma once

#include <Eigen/Geometry>
#include <filesystem>
#include <string>
#include <vector>

#include "bodyslam/core/options.h"
#include "bodyslam/datasets/convert_util.h"
#include "bodyslam/geometry/pose.h"

namespace bodyslam::datasets {

enum class PoseDirection { kCamToWorld, kWorldToCam };
inline constexpr EnumName<PoseDirection> kPoseDirectionNames[] = {
    {"cam_to_world", PoseDirection::kCamToWorld}, {"world_to_cam", PoseDirection::kWorldToCam}};

// UnityCam: how a frame finds its CSV row.
enum class UnityPairing { kNumber, kTime };
inline constexpr EnumName<UnityPairing> kUnityPairingNames[] = {{"number", UnityPairing::kNumber},
                                                                {"time", UnityPairing::kTime}};

struct EndoslamOptions {
  double position_unit_m = 1.0;
  PoseDirection pose_direction = PoseDirection::kCamToWorld;
  double fps = 20;
  std::vector<double> pinhole;
  std::filesystem::path calibration;
  UnityPairing unity_pairing = UnityPairing::kNumber;
  double unity_fps = 30;
  double unity_depth_scale = 1.0;
  double depth_unit_m = 1e-4;
  void Visit(OptionVisitor& v);
  void Check() const;
};

// True when `dir` looks like an EndoSLAM trajectory folder (Frames/ and Poses/).
bool LooksLikeEndoslam(const std::filesystem::path& dir);

// Converts one trajectory folder (Frames/ + Poses/*.xlsx, or UnityCam's Frames/ + Poses/*.csv +
// `Pixelwise Depths/`) into the sequence folder `out`. Errors name the file, cell or line.
ConvertSummary ConvertEndoslam(const std::filesystem::path& dir, const std::filesystem::path& out,
                               const EndoslamOptions& options, const FrameSelection& selection);

// A UnityCam pose (position `t`, rotation `q` with components as stored, x y z w, in Unity's
// left-handed world: x right, y up, z forward; camera looking along its +z with +y up) as an
// OpenCV-convention world_from_cam in a right-handed world:
//   world_from_cam = [ S R(q) F | S t ],  S = diag(1, 1, -1) (flip z), F = diag(1, -1, 1)
// F maps OpenCV camera axes (y down) to Unity camera axes (y up). det(S R F) = +1.
geometry::Pose3 UnityToOpenCv(const Eigen::Vector3d& t, const Eigen::Quaterniond& q);

}  // namespace bodyslam::datasets
