// Camera trajectories in TUM ("t tx ty tz qx qy qz qw") and KITTI (12 numbers, row-major 3x4)
// text formats. Poses are `world_from_cam` (camera-to-world), as both formats store them.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "bodyslam/geometry/pose.h"

namespace bodyslam::io {

struct StampedPose {
  double timestamp = 0;
  geometry::Pose3 world_from_cam = geometry::Pose3::Identity();
};
using Trajectory = std::vector<StampedPose>;

enum class TrajectoryFormat { kTum, kKitti };

// TUM: one pose per line, "t tx ty tz qx qy qz qw" separated by spaces, tabs or commas; lines
// starting with '#' and blank lines are skipped. A quaternion whose norm is within 1e-2 of 1 is
// normalised (real TUM files print 4 digits); otherwise, and for a wrong column count, a value that
// is not a number or is not finite, throws bodyslam::Error naming `path:line` and the problem.
Trajectory ReadTumTrajectory(const std::filesystem::path& path);
// Writes TUM with 17 significant digits (round-trips doubles exactly), atomically.
void WriteTumTrajectory(const std::filesystem::path& path, const Trajectory& traj);

// KITTI: 12 numbers per line (row-major [R | t]); timestamp = 0-based row index ('#' comments and
// blank lines are skipped and do not count as rows). The rotation block is kept exactly as read
// (not re-orthonormalised), as evo's file_interface.read_kitti_poses_file does; Eigen's
// Isometry3d stores it verbatim. Errors as for TUM.
Trajectory ReadKittiTrajectory(const std::filesystem::path& path);
// Writes KITTI with 17 significant digits (timestamps are not stored), atomically.
void WriteKittiTrajectory(const std::filesystem::path& path, const Trajectory& traj);

Trajectory ReadTrajectory(const std::filesystem::path& path, TrajectoryFormat format);
void WriteTrajectory(const std::filesystem::path& path, const Trajectory& traj,
                     TrajectoryFormat format);
// "tum" | "kitti"; anything else throws UsageError.
TrajectoryFormat ParseTrajectoryFormat(const std::string& name);
std::string TrajectoryFormatName(TrajectoryFormat format);

}  // namespace bodyslam::io
