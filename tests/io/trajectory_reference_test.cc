// Reads the real trajectories of ../shared/data/evo_reference and checks Umeyama alignment on them
// against the numbers evo computed (EXPECTED.md).
#include <gtest/gtest.h>

#include <cmath>

#include "bodyslam/geometry/umeyama.h"
#include "bodyslam/io/trajectory.h"
#include "support/test_support.h"

namespace bodyslam::io {
namespace {

namespace fs = std::filesystem;

// Positions of the associated pairs: for each pose of `est` (the shorter trajectory), the `gt`
// pose with the nearest timestamp, kept when within max_diff (evo's associate_trajectories).
void Associate(const Trajectory& gt, const Trajectory& est, double max_diff,
               Eigen::Matrix3Xd* gt_xyz, Eigen::Matrix3Xd* est_xyz) {
  std::vector<std::pair<size_t, size_t>> pairs;
  for (size_t i = 0; i < est.size(); ++i) {
    size_t best = 0;
    for (size_t j = 1; j < gt.size(); ++j) {
      if (std::abs(gt[j].timestamp - est[i].timestamp) <
          std::abs(gt[best].timestamp - est[i].timestamp)) {
        best = j;
      }
    }
    if (std::abs(gt[best].timestamp - est[i].timestamp) < max_diff) pairs.emplace_back(best, i);
  }
  gt_xyz->resize(3, pairs.size());
  est_xyz->resize(3, pairs.size());
  for (size_t k = 0; k < pairs.size(); ++k) {
    gt_xyz->col(k) = gt[pairs[k].first].world_from_cam.translation();
    est_xyz->col(k) = est[pairs[k].second].world_from_cam.translation();
  }
}

double AlignedRmse(const geometry::Sim3& s, const Eigen::Matrix3Xd& est,
                   const Eigen::Matrix3Xd& gt) {
  double sum = 0;
  for (Eigen::Index i = 0; i < est.cols(); ++i)
    sum += (s.Apply(est.col(i)) - gt.col(i)).squaredNorm();
  return std::sqrt(sum / est.cols());
}

TEST(TrajectoryReference, ReadsEvoTestTrajectories) {
  BODYSLAM_REQUIRE_SHARED(shared);
  const fs::path dir = shared / "data" / "evo_reference";
  EXPECT_EQ(ReadKittiTrajectory(dir / "KITTI_00_gt.txt").size(), 4541u);
  EXPECT_EQ(ReadKittiTrajectory(dir / "KITTI_00_ORB.txt").size(), 4541u);
  EXPECT_EQ(ReadKittiTrajectory(dir / "KITTI_00_SPTAM.txt").size(), 4541u);
  for (const char* name : {"fr2_desk_groundtruth.txt", "fr2_desk_ORB_kf_mono.txt",
                           "freiburg1_xyz-groundtruth.txt", "freiburg1_xyz-ORB_kf_mono.txt",
                           "freiburg1_xyz-rgbdslam.txt", "freiburg1_xyz-rgbdslam_drift.txt"}) {
    const Trajectory t = ReadTumTrajectory(dir / name);
    EXPECT_GT(t.size(), 10u) << name;
    for (const StampedPose& p : t) {
      ASSERT_NEAR(p.world_from_cam.linear().determinant(), 1.0, 1e-12) << name;
    }
  }
}

TEST(TrajectoryReference, UmeyamaMatchesEvoOnFr1Xyz) {
  BODYSLAM_REQUIRE_SHARED(shared);
  const fs::path dir = shared / "data" / "evo_reference";
  const Trajectory gt = ReadTumTrajectory(dir / "freiburg1_xyz-groundtruth.txt");
  const Trajectory est = ReadTumTrajectory(dir / "freiburg1_xyz-ORB_kf_mono.txt");
  Eigen::Matrix3Xd gt_xyz, est_xyz;
  Associate(gt, est, 0.01, &gt_xyz, &est_xyz);
  ASSERT_EQ(gt_xyz.cols(), 32);
  // EXPECTED.md: sim3 scale 1.105622, APE rmse 0.009755; se3 APE rmse 0.024302.
  const geometry::Sim3 sim3 = geometry::Umeyama(est_xyz, gt_xyz, true);
  EXPECT_NEAR(sim3.scale, 1.105622, 5e-7);
  EXPECT_NEAR(AlignedRmse(sim3, est_xyz, gt_xyz), 0.009755, 5e-7);
  const geometry::Sim3 se3 = geometry::Umeyama(est_xyz, gt_xyz, false);
  EXPECT_NEAR(AlignedRmse(se3, est_xyz, gt_xyz), 0.024302, 5e-7);
}

TEST(TrajectoryReference, UmeyamaMatchesEvoOnFr2Desk) {
  BODYSLAM_REQUIRE_SHARED(shared);
  const fs::path dir = shared / "data" / "evo_reference";
  const Trajectory gt = ReadTumTrajectory(dir / "fr2_desk_groundtruth.txt");
  const Trajectory est = ReadTumTrajectory(dir / "fr2_desk_ORB_kf_mono.txt");
  Eigen::Matrix3Xd gt_xyz, est_xyz;
  Associate(gt, est, 0.01, &gt_xyz, &est_xyz);
  ASSERT_EQ(gt_xyz.cols(), 118);
  // EXPECTED.md: sim3 scale 2.228022, APE rmse 0.007729; se3 APE rmse 0.939049.
  const geometry::Sim3 sim3 = geometry::Umeyama(est_xyz, gt_xyz, true);
  EXPECT_NEAR(sim3.scale, 2.228022, 5e-7);
  EXPECT_NEAR(AlignedRmse(sim3, est_xyz, gt_xyz), 0.007729, 5e-7);
  EXPECT_NEAR(AlignedRmse(geometry::Umeyama(est_xyz, gt_xyz, false), est_xyz, gt_xyz), 0.939049,
              5e-7);
}

TEST(TrajectoryReference, UmeyamaMatchesEvoOnKitti) {
  BODYSLAM_REQUIRE_SHARED(shared);
  const fs::path dir = shared / "data" / "evo_reference";
  const Trajectory gt = ReadKittiTrajectory(dir / "KITTI_00_gt.txt");
  for (const auto& [name, expected] :
       {std::pair<const char*, double>{"KITTI_00_ORB.txt", 1.3034497145650266},
        {"KITTI_00_SPTAM.txt", 3.738487907582613}}) {
    const Trajectory est = ReadKittiTrajectory(dir / name);
    ASSERT_EQ(est.size(), gt.size());
    Eigen::Matrix3Xd gt_xyz(3, gt.size()), est_xyz(3, est.size());
    for (size_t i = 0; i < gt.size(); ++i) {
      gt_xyz.col(i) = gt[i].world_from_cam.translation();
      est_xyz.col(i) = est[i].world_from_cam.translation();
    }
    const geometry::Sim3 se3 = geometry::Umeyama(est_xyz, gt_xyz, false);
    EXPECT_NEAR(AlignedRmse(se3, est_xyz, gt_xyz), expected, 1e-9 * expected) << name;
  }
}

}  // namespace
}  // namespace bodyslam::io
