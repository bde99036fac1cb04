#include "bodyslam/slam/graph/keyframes.h"

#include <cmath>

namespace bodyslam::slam {

void KeyframeOptions::Visit(OptionVisitor& v) {
  v.Field("min_translation", min_translation,
          "New keyframe after this motion (metres) since the last keyframe.");
  v.Field("min_rotation_deg", min_rotation_deg,
          "New keyframe after this rotation (degrees) since the last keyframe.");
  v.Field("max_interval", max_interval, "A keyframe at least every this many frames (0 = off).");
}

void KeyframeOptions::Check() const {
  CHECK_OPTION_GT(min_translation, 0);
  CHECK_OPTION_GT(min_rotation_deg, 0);
  CheckOption(max_interval >= 0, "max_interval", "must be >= 0 (0 = no limit)");
}

KeyframeSelector::KeyframeSelector(const KeyframeOptions& options) : options_(options) {
  options_.Check();
}

bool KeyframeSelector::IsKeyframe(const geometry::Pose3& last_from_cur,
                                  int frames_since_last) const {
  if (options_.max_interval > 0 && frames_since_last >= options_.max_interval) return true;
  if (last_from_cur.translation().norm() >= options_.min_translation) return true;
  const double angle_deg =
      geometry::RotationDistance(geometry::Pose3::Identity(), last_from_cur) * 180.0 / M_PI;
  return angle_deg >= options_.min_rotation_deg;
}

bool KeyframeSelector::Consider(int frame_index, const geometry::Pose3& world_from_cam) {
  if (last_frame_ < 0 ||
      IsKeyframe(geometry::RelativePose(last_pose_, world_from_cam), frame_index - last_frame_)) {
    last_frame_ = frame_index;
    last_pose_ = world_from_cam;
    return true;
  }
  return false;
}

}  // namespace bodyslam::slam
