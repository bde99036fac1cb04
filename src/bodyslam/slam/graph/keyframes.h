// Keyframe selection: a frame becomes a keyframe when the camera has moved or turned enough since
// the last keyframe, or when too many frames have passed.
#pragma once

#include "bodyslam/core/options.h"
#include "bodyslam/geometry/pose.h"

namespace bodyslam::slam {

struct KeyframeOptions {
  double min_translation = 0.004;
  double min_rotation_deg = 5.0;
  int max_interval = 15;

  void Visit(bodyslam::OptionVisitor& v);
  void Check() const;
};

class KeyframeSelector {
 public:
  explicit KeyframeSelector(const KeyframeOptions& options);  // checks options (ConfigError)

  // Whether frame `frame_index` (increasing) at world_from_cam becomes a keyframe; if so it is
  // remembered as the last keyframe. The first frame considered is always a keyframe.
  bool Consider(int frame_index, const geometry::Pose3& world_from_cam);

  // The test alone, for the motion since the last keyframe.
  bool IsKeyframe(const geometry::Pose3& last_keyframe_from_cur, int frames_since_last) const;

  bool has_keyframe() const { return last_frame_ >= 0; }
  int last_keyframe_frame() const { return last_frame_; }
  const geometry::Pose3& last_keyframe_pose() const { return last_pose_; }
  // After a pose-graph update, the last keyframe's corrected pose.
  void UpdateLastKeyframePose(const geometry::Pose3& world_from_cam) {
    last_pose_ = world_from_cam;
  }

 private:
  KeyframeOptions options_;
  int last_frame_ = -1;
  geometry::Pose3 last_pose_ = geometry::Pose3::Identity();
};

}  // namespace bodyslam::slam
