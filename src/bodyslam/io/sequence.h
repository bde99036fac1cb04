// The sequence format (docs/architecture.md): SEQ/rgb/*.png, optional SEQ/depth/*.png (16-bit),
// optional SEQ/groundtruth.txt (TUM, world_from_cam), SEQ/intrinsics.yaml; or a video file with
// an intrinsics file.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <filesystem>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "bodyslam/geometry/pose.h"
#include "bodyslam/io/trajectory.h"

namespace bodyslam::io {

class VideoReader;

struct Intrinsics {
  int width = 0, height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;
  double depth_unit_m = 1e-4;      // metres per depth PNG unit
  std::vector<double> distortion;  // OpenCV order k1 k2 p1 p2 [k3 ...]; empty = none
  double fps = 30.0;
  int num_frames = -1;  // -1 = unknown
  Eigen::Matrix3d K() const;
  // Throws Error naming `where` and the key when a value is out of range.
  void Check(const std::string& where) const;
};

// Reads intrinsics.yaml (yaml-cpp). Required: width, height, fx, fy, cx, cy. Optional:
// depth_unit_m, distortion, fps, num_frames. Other keys are accepted with a log::Warn. Missing or
// invalid values throw Error naming the file and the key (and the line when known).
Intrinsics ReadIntrinsics(const std::filesystem::path& path);
// Atomic; 17 significant digits.
void WriteIntrinsics(const std::filesystem::path& path, const Intrinsics& intr);

class Sequence {
 public:
  // A folder (rgb/, optional depth/ and groundtruth.txt, intrinsics.yaml or `intrinsics`) or a
  // video file (intrinsics from `intrinsics`, else `<video>.intrinsics.yaml`, else
  // `intrinsics.yaml` beside the video; when none exists, Error). For a video the frame size must
  // match the intrinsics and fps comes from the video. Errors name the file.
  static Sequence Open(const std::filesystem::path& folder_or_video,
                       const std::filesystem::path& intrinsics = {});
  ~Sequence();
  Sequence(Sequence&&) noexcept;
  Sequence& operator=(Sequence&&) noexcept;

  size_t size() const;
  const Intrinsics& intrinsics() const { return intrinsics_; }
  const std::filesystem::path& path() const { return path_; }
  bool is_video() const { return is_video_; }

  // Frame i as CV_8UC3 BGR. Errors name the frame (`rgb/000009.png`, `video.mp4 frame 9`); a frame
  // whose size differs from the intrinsics is an Error naming it. Not thread-safe for videos.
  cv::Mat Rgb(size_t i) const;

  bool has_depth() const { return !depth_files_.empty(); }
  // Depth of frame i in metres (CV_32FC1, 0 = invalid). Error when there is no depth.
  cv::Mat Depth(size_t i) const;

  bool has_groundtruth() const { return !groundtruth_.empty(); }
  // Line i <-> frame i (a count mismatch is an Error at Open).
  const Trajectory& groundtruth() const { return groundtruth_; }

  // Ground-truth timestamp of frame i when groundtruth.txt exists, else i / fps.
  double Timestamp(size_t i) const;
  // "rgb/000009.png" or "video.mp4#9".
  std::string FrameName(size_t i) const;

 private:
  Sequence() = default;
  void CheckIndex(size_t i) const;
  std::filesystem::path path_;
  bool is_video_ = false;
  Intrinsics intrinsics_;
  std::vector<std::filesystem::path> rgb_files_;    // relative to path_
  std::vector<std::filesystem::path> depth_files_;  // relative to path_
  Trajectory groundtruth_;
  size_t video_frames_ = 0;
  std::unique_ptr<VideoReader> video_;  // mutable state of a const Rgb(); see above
};

// Writes a sequence folder frame by frame: SEQ/rgb/%06d.png, SEQ/depth/%06d.png,
// SEQ/groundtruth.txt and SEQ/intrinsics.yaml.
class SequenceWriter {
 public:
  // Creates dir/rgb (and dir/depth on the first depth frame). In an existing folder it first
  // removes dir/intrinsics.yaml (so the folder reads as incomplete until Finish()),
  // dir/groundtruth.txt and the `NNNNNN.png` frames an earlier writer left in rgb/ and depth/;
  // other files are left alone. Throws Error when the intrinsics are invalid.
  SequenceWriter(const std::filesystem::path& dir, const Intrinsics& intr);

  // bgr: CV_8UC3 of the intrinsics' size. depth_m: CV_32FC1 metres or empty (no depth; either
  // every frame has depth or none does). world_from_cam: either every frame has one or none.
  // The timestamp is stored in groundtruth.txt, so only when poses are given; a folder without
  // groundtruth.txt reads back with timestamps i / fps (docs/architecture.md). Errors name the
  // frame file.
  void Add(const cv::Mat& bgr, const cv::Mat& depth_m, double timestamp,
           const std::optional<geometry::Pose3>& world_from_cam);

  // Writes groundtruth.txt (when poses were given) and then intrinsics.yaml with num_frames set,
  // both atomically; intrinsics.yaml last so a folder without it is visibly incomplete.
  void Finish();
  size_t size() const { return count_; }
  const std::filesystem::path& dir() const { return dir_; }

 private:
  std::filesystem::path dir_;
  Intrinsics intrinsics_;
  size_t count_ = 0;
  std::optional<bool> has_depth_, has_pose_;
  Trajectory groundtruth_;
  bool finished_ = false;
};

}  // namespace bodyslam::io
