#include "bodyslam/slam/graph/loop_detector.h"

#include <algorithm>
#include <cmath>

#include "bodyslam/core/error.h"

namespace bodyslam::slam {

void LoopDetectorOptions::Visit(OptionVisitor& v) {
  v.Field("enabled", enabled, "Detect loop closures between keyframes.");
  v.Field("min_keyframe_gap", min_keyframe_gap,
          "Candidates lie at least this many keyframes before the new one.");
  v.Field("max_candidates", max_candidates, "Best-matching candidates verified per keyframe.");
  v.Field("min_matches", min_matches, "Ratio-test matches for a keyframe to be a candidate.");
  v.Field("max_search_distance", max_search_distance,
          "Search only keyframes this close (metres) by the current poses; 0 = all (appearance "
          "only).");
  v.Field("store_closed", store_closed,
          "Keep keyframes that closed a loop as candidates for later loops too.\n"
          "false: a place is represented by the keyframes first stored there, so the candidates\n"
          "(and the matching work per keyframe) grow with the places visited, not with the\n"
          "revisits.");
  v.Field("min_depth", min_depth, "Smallest usable keyframe depth (metres).");
  v.Field("max_depth", max_depth, "Largest usable keyframe depth (metres).");
  v.Field("translation_sigma", translation_sigma,
          "Std of a verified loop's translation (metres), for its edge information.");
  v.Field("rotation_sigma_deg", rotation_sigma_deg,
          "Std of a verified loop's rotation (degrees), for its edge information.");
  v.Section("features", features, "ORB features of keyframes.");
  v.Section("pnp", pnp,
            "PnP RANSAC verification of a candidate (stricter than the per-frame odometry's).");
}

void LoopDetectorOptions::Check() const {
  CHECK_OPTION_GE(min_keyframe_gap, 1);
  CHECK_OPTION_GE(max_candidates, 1);
  CHECK_OPTION_GE(min_matches, 4);
  CheckOption(max_search_distance >= 0, "max_search_distance", "must be >= 0 (0 = all)");
  CHECK_OPTION_GE(min_depth, 0);
  CHECK_OPTION_GT(max_depth, min_depth);
  CHECK_OPTION_GT(translation_sigma, 0);
  CHECK_OPTION_GT(rotation_sigma_deg, 0);
  CheckSection("features", features);
  CheckSection("pnp", pnp);
}

struct LoopDetector::Impl {
  LoopDetectorOptions options;
  io::Intrinsics intrinsics;
  std::unique_ptr<FeatureExtractor> extractor;
  struct Keyframe {
    int id;
    PreparedFrame frame;  // keypoints, descriptors, 3D points (no images)
    geometry::Pose3 world_from_cam;
  };
  std::vector<Keyframe> keyframes;  // in insertion order (increasing id)
};

LoopDetector::LoopDetector(const LoopDetectorOptions& options, const io::Intrinsics& intrinsics)
    : impl_(std::make_unique<Impl>()) {
  options.Check();
  intrinsics.Check("LoopDetector intrinsics");
  impl_->options = options;
  impl_->intrinsics = intrinsics;
  impl_->extractor =
      std::make_unique<FeatureExtractor>(FeatureType::kOrb, options.features, intrinsics);
}

LoopDetector::~LoopDetector() = default;
LoopDetector::LoopDetector(LoopDetector&&) noexcept = default;
LoopDetector& LoopDetector::operator=(LoopDetector&&) noexcept = default;

size_t LoopDetector::size() const { return impl_->keyframes.size(); }

void LoopDetector::UpdatePoses(const std::map<int, geometry::Pose3>& world_from_cam) {
  for (auto& kf : impl_->keyframes) {
    const auto it = world_from_cam.find(kf.id);
    if (it != world_from_cam.end()) kf.world_from_cam = it->second;
  }
}

std::vector<LoopClosure> LoopDetector::AddKeyframe(int id, const cv::Mat& image,
                                                   const cv::Mat& depth_m,
                                                   const geometry::Pose3& world_from_cam) {
  const LoopDetectorOptions& o = impl_->options;
  if (!impl_->keyframes.empty() && id <= impl_->keyframes.back().id)
    throw Error(Str("LoopDetector: keyframe id ", id, " is not after the last one (",
                    impl_->keyframes.back().id, ")"));
  Impl::Keyframe kf{id,
                    impl_->extractor->Prepare(image, depth_m, o.min_depth, o.max_depth,
                                              /*keep_images=*/false),
                    world_from_cam};
  std::vector<LoopClosure> loops;
  // Eligible: stored keyframes whose id is at least min_keyframe_gap below the new one's (ids
  // increase, so they are a prefix of the stored ones).
  int n_old = 0;
  while (n_old < static_cast<int>(impl_->keyframes.size()) &&
         impl_->keyframes[n_old].id <= id - o.min_keyframe_gap)
    ++n_old;
  if (o.enabled && n_old > 0) {
    // Rank the eligible keyframes by their ratio-test matches with the new one.
    std::vector<std::pair<int, int>> ranked;  // (matches, index)
    for (int i = 0; i < n_old; ++i) {
      const Impl::Keyframe& old = impl_->keyframes[i];
      if (o.max_search_distance > 0 &&
          (old.world_from_cam.translation() - world_from_cam.translation()).norm() >
              o.max_search_distance)
        continue;
      const int m =
          static_cast<int>(MatchDescriptors(kf.frame.descriptors, old.frame.descriptors,
                                            impl_->extractor->norm_type(), o.features.ratio_test)
                               .size());
      if (m >= o.min_matches) ranked.emplace_back(m, i);
    }
    std::sort(ranked.begin(), ranked.end(), std::greater<>());
    if (static_cast<int>(ranked.size()) > o.max_candidates) ranked.resize(o.max_candidates);
    const double rot_sigma = o.rotation_sigma_deg * M_PI / 180.0;
    for (const auto& [m, i] : ranked) {
      const Impl::Keyframe& old = impl_->keyframes[i];
      const PnpResult pnp = SolveFramePnp(old.frame, kf.frame, impl_->extractor->norm_type(),
                                          o.features.ratio_test, impl_->intrinsics, o.pnp);
      if (!pnp.ok) continue;
      LoopClosure loop;
      loop.old_id = old.id;
      loop.new_id = id;
      loop.old_from_new = geometry::InversePose(pnp.query_from_ref);
      loop.information = InformationFromCovariance(StepCovariance(
          o.translation_sigma * o.translation_sigma * Eigen::Matrix3d::Identity(), rot_sigma));
      loop.quality = pnp.quality;
      loops.push_back(loop);
    }
    std::sort(loops.begin(), loops.end(), [](const LoopClosure& a, const LoopClosure& b) {
      return a.quality.inliers > b.quality.inliers;
    });
  }
  if (o.store_closed || loops.empty()) impl_->keyframes.push_back(std::move(kf));
  return loops;
}

}  // namespace bodyslam::slam
