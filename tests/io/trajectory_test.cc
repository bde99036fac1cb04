#include "bodyslam/io/trajectory.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <sstream>

#include "bodyslam/core/error.h"
#include "bodyslam/core/file_util.h"
#include "bodyslam/geometry/rotation.h"
#include "support/test_support.h"

namespace bodyslam::io {
namespace {

namespace fs = std::filesystem;

Trajectory RandomTrajectory(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> d(0.0, 1.0);
  Trajectory traj;
  for (int i = 0; i < n; ++i) {
    const Eigen::Quaterniond q = Eigen::Quaterniond(d(rng), d(rng), d(rng), d(rng)).normalized();
    traj.push_back(
        {1.7e9 + i / 30.0 + d(rng) * 1e-3,
         geometry::MakePose(q.toRotationMatrix(), Eigen::Vector3d(d(rng), d(rng), d(rng)))});
  }
  return traj;
}

// Expects `fn` to throw bodyslam::Error whose message contains every string in `parts`.
template <typename Fn>
void ExpectErrorContaining(Fn fn, const std::vector<std::string>& parts) {
  try {
    fn();
    FAIL() << "expected bodyslam::Error";
  } catch (const Error& e) {
    for (const auto& p : parts)
      EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << e.what();
  }
}

TEST(Trajectory, TumRoundTrip) {
  const fs::path dir = testing::TempDir("tum");
  const Trajectory traj = RandomTrajectory(50, 1);
  WriteTumTrajectory(dir / "a.txt", traj);
  const Trajectory back = ReadTumTrajectory(dir / "a.txt");
  ASSERT_EQ(back.size(), traj.size());
  for (size_t i = 0; i < traj.size(); ++i) {
    EXPECT_EQ(back[i].timestamp, traj[i].timestamp);  // 17 digits: exact
    EXPECT_EQ(back[i].world_from_cam.translation(), traj[i].world_from_cam.translation());
    EXPECT_LT((back[i].world_from_cam.linear() - traj[i].world_from_cam.linear()).norm(), 1e-14);
  }
  // Writing what was read reproduces timestamps and positions exactly; the quaternion goes through
  // a rotation matrix (Pose3 stores no quaternion), so it is reproduced to rounding.
  WriteTumTrajectory(dir / "b.txt", back);
  const Trajectory again = ReadTumTrajectory(dir / "b.txt");
  ASSERT_EQ(again.size(), traj.size());
  for (size_t i = 0; i < traj.size(); ++i) {
    EXPECT_EQ(again[i].timestamp, traj[i].timestamp);
    EXPECT_EQ(again[i].world_from_cam.translation(), traj[i].world_from_cam.translation());
    const Eigen::Quaterniond qa(traj[i].world_from_cam.linear());
    const Eigen::Quaterniond qb(again[i].world_from_cam.linear());
    EXPECT_LT(std::min((qa.coeffs() - qb.coeffs()).norm(), (qa.coeffs() + qb.coeffs()).norm()),
              1e-15);
  }
  // One line per pose; the written quaternion has qw >= 0 and unit norm.
  std::istringstream text(ReadFileToString(dir / "a.txt"));
  std::string line;
  int lines = 0;
  while (std::getline(text, line)) {
    ++lines;
    std::istringstream fields(line);
    double v[8];
    for (double& x : v) ASSERT_TRUE(fields >> x) << line;
    EXPECT_GE(v[7], 0.0) << line;
    EXPECT_NEAR(std::sqrt(v[4] * v[4] + v[5] * v[5] + v[6] * v[6] + v[7] * v[7]), 1.0, 1e-15);
  }
  EXPECT_EQ(lines, 50);
}

TEST(Trajectory, TumReadsCommentsBlankLinesAndOrder) {
  const fs::path dir = testing::TempDir("tum_parse");
  // 90 degrees about z (qz = qw = 0.7071, 4 digits as real TUM files print them).
  WriteFileAtomic(dir / "gt.txt",
                  "# timestamp tx ty tz qx qy qz qw\n"
                  "\n"
                  "1.5 1 2 3 0 0 0.7071 0.7071\r\n"
                  "   \t\n"
                  "2.5,4,5,6,0,0,0,1\n");
  const Trajectory t = ReadTumTrajectory(dir / "gt.txt");
  ASSERT_EQ(t.size(), 2u);
  EXPECT_EQ(t[0].timestamp, 1.5);
  EXPECT_EQ(t[0].world_from_cam.translation(), Eigen::Vector3d(1, 2, 3));
  const Eigen::Vector3d x_in_world = t[0].world_from_cam.linear() * Eigen::Vector3d::UnitX();
  EXPECT_LT((x_in_world - Eigen::Vector3d::UnitY()).norm(), 1e-12);     // w last: qw = 0.7071
  EXPECT_NEAR(t[0].world_from_cam.linear().determinant(), 1.0, 1e-14);  // normalised
  EXPECT_TRUE(t[1].world_from_cam.linear().isIdentity());
}

TEST(Trajectory, TumMalformedLinesNamePathAndLine) {
  const fs::path dir = testing::TempDir("tum_bad");
  const fs::path p = dir / "bad.txt";
  const std::string good = "0 0 0 0 0 0 0 1\n";
  WriteFileAtomic(p, good + "# c\n1 0 0 0 0 0 1\n");
  ExpectErrorContaining([&] { ReadTumTrajectory(p); }, {p.string() + ":3", "expected 8", "got 7"});
  WriteFileAtomic(p, good + good + "1 0 0 abc 0 0 0 1\n");
  ExpectErrorContaining([&] { ReadTumTrajectory(p); }, {p.string() + ":3", "not a number", "abc"});
  WriteFileAtomic(p, "1 0 0 nan 0 0 0 1\n");
  ExpectErrorContaining([&] { ReadTumTrajectory(p); }, {p.string() + ":1", "not a finite"});
  WriteFileAtomic(p, good + "1 0 0 0 0 0 0 1 5\n");
  ExpectErrorContaining([&] { ReadTumTrajectory(p); }, {p.string() + ":2", "got 9"});
  WriteFileAtomic(p, good + "2 0 0 0 0 0 0 1.5\n");
  ExpectErrorContaining([&] { ReadTumTrajectory(p); },
                        {p.string() + ":2", "non-unit quaternion", "norm 1.5"});
  WriteFileAtomic(p, "2 0 0 0 0 0 0 0\n");
  ExpectErrorContaining([&] { ReadTumTrajectory(p); }, {p.string() + ":1", "non-unit quaternion"});
  ExpectErrorContaining([&] { ReadTumTrajectory(dir / "missing.txt"); }, {"missing.txt"});
}

TEST(Trajectory, KittiRoundTripKeepsMatrixAsRead) {
  const fs::path dir = testing::TempDir("kitti");
  Trajectory traj = RandomTrajectory(20, 2);
  WriteKittiTrajectory(dir / "a.txt", traj);
  const Trajectory back = ReadKittiTrajectory(dir / "a.txt");
  ASSERT_EQ(back.size(), traj.size());
  for (size_t i = 0; i < traj.size(); ++i) {
    EXPECT_EQ(back[i].timestamp, static_cast<double>(i));
    EXPECT_EQ(back[i].world_from_cam.matrix(), traj[i].world_from_cam.matrix());  // exact
  }
  // A slightly non-orthonormal rotation block is kept verbatim (as evo does).
  WriteFileAtomic(dir / "c.txt",
                  "# comment\n1.001 0 0 1 0 1 0 2 0 0 1 3\n\n1 0 0 0 0 1 0 0 0 0 1 0\n");
  const Trajectory c = ReadKittiTrajectory(dir / "c.txt");
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c[0].world_from_cam.linear()(0, 0), 1.001);
  EXPECT_EQ(c[0].world_from_cam.translation(), Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(c[1].timestamp, 1.0);
  WriteKittiTrajectory(dir / "b.txt", back);
  EXPECT_EQ(ReadFileToString(dir / "a.txt"), ReadFileToString(dir / "b.txt"));
}

TEST(Trajectory, KittiMalformedLineNamesPathAndLine) {
  const fs::path dir = testing::TempDir("kitti_bad");
  const fs::path p = dir / "bad.txt";
  WriteFileAtomic(p, "1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 0 0 1 0 0 0 0 1\n");
  ExpectErrorContaining([&] { ReadKittiTrajectory(p); },
                        {p.string() + ":2", "expected 12", "got 11"});
  WriteFileAtomic(p, "1 0 0 0 0 1 0 0 0 0 1 x\n");
  ExpectErrorContaining([&] { ReadTrajectory(p, TrajectoryFormat::kKitti); },
                        {p.string() + ":1", "'x'"});
}

TEST(Trajectory, ParseFormat) {
  EXPECT_EQ(ParseTrajectoryFormat("tum"), TrajectoryFormat::kTum);
  EXPECT_EQ(ParseTrajectoryFormat("kitti"), TrajectoryFormat::kKitti);
  EXPECT_THROW(ParseTrajectoryFormat("euroc"), UsageError);
  EXPECT_EQ(TrajectoryFormatName(TrajectoryFormat::kKitti), "kitti");
}

}  // namespace
}  // namespace bodyslam::io
