// Conformance with evo and with the SCARED snippet protocol, on the reference data of
// ../shared/data/evo_reference/ and ../shared/data/scared_poses/. Every value is the one printed
// in that folder's EXPECTED.md (computed there with evo's own code, commit 26d0953, and with
// EndoDAC's evaluate_pose.py procedure); a value agrees when it rounds to the printed digits.
#include <gtest/gtest.h>

#include <cmath>
#include <iomanip>
#include <string>

#include "bodyslam/eval/trajectory_metrics.h"
#include "bodyslam/io/trajectory.h"
#include "support/test_support.h"

namespace bodyslam::eval {
namespace {

namespace fs = std::filesystem;

// |ours - printed| <= half a unit of the printed value's last digit (plus a hair for the binary
// representation of the printed decimal).
::testing::AssertionResult MatchesPrinted(double ours, const std::string& printed) {
  const double expected = std::stod(printed);
  const auto dot = printed.find('.');
  const int decimals = dot == std::string::npos ? 0 : static_cast<int>(printed.size() - dot - 1);
  const double half_unit = 0.5 * std::pow(10.0, -decimals);
  if (std::abs(ours - expected) <= half_unit * (1 + 1e-9)) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "ours " << std::setprecision(17) << ours << " vs printed "
                                       << printed << " (tolerance " << half_unit << ")";
}

// For the 16-digit KITTI figures: within 1e-9 relative (EXPECTED.md's rule).
::testing::AssertionResult MatchesRelative(double ours, double expected, double rel = 1e-9) {
  if (std::abs(ours - expected) <= rel * std::abs(expected)) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure()
         << "ours " << std::setprecision(17) << ours << " vs " << expected << " (rel "
         << (ours - expected) / expected << ")";
}

TrajectoryEvalResult Evaluate(const fs::path& gt, const fs::path& est, io::TrajectoryFormat format,
                              const std::string& align, double delta = 1,
                              const std::string& unit = "frames") {
  TrajectoryEvalOptions o;
  o.align = ValueOf(align, kAlignmentNames, "align");
  o.delta = delta;
  o.delta_unit = ValueOf(unit, kDeltaUnitNames, "delta_unit");
  return EvaluateTrajectory(io::ReadTrajectory(gt, format), io::ReadTrajectory(est, format), o);
}

TEST(EvoConformance, Fr1XyzOrb) {
  BODYSLAM_REQUIRE_SHARED(shared);
  const fs::path d = shared / "data/evo_reference";
  const auto gt = d / "freiburg1_xyz-groundtruth.txt", est = d / "freiburg1_xyz-ORB_kf_mono.txt";
  const auto tum = io::TrajectoryFormat::kTum;
  const auto none = Evaluate(gt, est, tum, "none");
  EXPECT_EQ(none.pairs, 32u);
  EXPECT_TRUE(MatchesPrinted(none.ate_stats.rmse, "2.025142"));
  EXPECT_TRUE(MatchesPrinted(Evaluate(gt, est, tum, "se3").ate_stats.rmse, "0.024302"));
  const auto sim3 = Evaluate(gt, est, tum, "sim3");
  EXPECT_TRUE(MatchesPrinted(sim3.scale, "1.105622"));
  EXPECT_TRUE(MatchesPrinted(sim3.ate_stats.rmse, "0.009755"));
  EXPECT_TRUE(MatchesPrinted(sim3.ate_stats.mean, "0.008219"));
  EXPECT_TRUE(MatchesPrinted(sim3.ate_stats.median, "0.007909"));
  EXPECT_TRUE(MatchesPrinted(sim3.ate_stats.std, "0.005254"));
  EXPECT_TRUE(MatchesPrinted(sim3.ate_stats.min, "0.001877"));
  EXPECT_TRUE(MatchesPrinted(sim3.ate_stats.max, "0.027924"));
  EXPECT_EQ(sim3.rte_stats.n, 31u);
  EXPECT_TRUE(MatchesPrinted(sim3.rte_stats.rmse, "0.013835"));
  EXPECT_TRUE(MatchesPrinted(sim3.rre_stats.rmse, "0.884849"));
  EXPECT_TRUE(MatchesPrinted(sim3.rre_stats.mean, "0.787725"));
  EXPECT_TRUE(MatchesPrinted(sim3.ape_rot_stats.rmse, "2.371824"));
}

TEST(EvoConformance, Fr1XyzRgbdslam) {
  BODYSLAM_REQUIRE_SHARED(shared);
  const fs::path d = shared / "data/evo_reference";
  const auto gt = d / "freiburg1_xyz-groundtruth.txt", est = d / "freiburg1_xyz-rgbdslam.txt";
  const auto tum = io::TrajectoryFormat::kTum;
  const auto se3 = Evaluate(gt, est, tum, "se3");
  EXPECT_EQ(se3.pairs, 785u);
  EXPECT_TRUE(MatchesPrinted(se3.ate_stats.rmse, "0.013470"));
  const auto sim3 = Evaluate(gt, est, tum, "sim3");
  EXPECT_TRUE(MatchesPrinted(sim3.scale, "1.008001"));
  EXPECT_TRUE(MatchesPrinted(sim3.ate_stats.rmse, "0.013389"));
  const auto none = Evaluate(gt, est, tum, "none");
  EXPECT_TRUE(MatchesPrinted(none.rte_stats.rmse, "0.005764"));
  EXPECT_TRUE(MatchesPrinted(none.rre_stats.rmse, "0.353613"));
}

TEST(EvoConformance, Fr2DeskOrb) {
  BODYSLAM_REQUIRE_SHARED(shared);
  const fs::path d = shared / "data/evo_reference";
  const auto gt = d / "fr2_desk_groundtruth.txt", est = d / "fr2_desk_ORB_kf_mono.txt";
  const auto tum = io::TrajectoryFormat::kTum;
  const auto se3 = Evaluate(gt, est, tum, "se3");
  EXPECT_EQ(se3.pairs, 118u);
  EXPECT_TRUE(MatchesPrinted(se3.ate_stats.rmse, "0.939049"));
  const auto sim3 = Evaluate(gt, est, tum, "sim3");
  EXPECT_TRUE(MatchesPrinted(sim3.scale, "2.228022"));
  EXPECT_TRUE(MatchesPrinted(sim3.ate_stats.rmse, "0.007729"));
  EXPECT_TRUE(MatchesPrinted(sim3.ate_stats.std, "0.003046"));
  EXPECT_TRUE(MatchesPrinted(sim3.rte_stats.rmse, "0.007069"));
  EXPECT_TRUE(MatchesPrinted(sim3.rre_stats.rmse, "0.387091"));
}

TEST(EvoConformance, Kitti00) {
  BODYSLAM_REQUIRE_SHARED(shared);
  const fs::path d = shared / "data/evo_reference";
  const auto kitti = io::TrajectoryFormat::kKitti;
  const auto gt = d / "KITTI_00_gt.txt";
  const auto orb = Evaluate(gt, d / "KITTI_00_ORB.txt", kitti, "se3");
  EXPECT_EQ(orb.pairs, 4541u);
  EXPECT_TRUE(MatchesRelative(orb.ate_stats.rmse, 1.3034497145650266));
  EXPECT_TRUE(MatchesRelative(Evaluate(gt, d / "KITTI_00_SPTAM.txt", kitti, "se3").ate_stats.rmse,
                              3.738487907582613));
  EXPECT_TRUE(
      MatchesRelative(Evaluate(gt, d / "KITTI_00_ORB.txt", kitti, "none", 10, "m").rte_stats.rmse,
                      0.22626134329310163));
  EXPECT_TRUE(
      MatchesRelative(Evaluate(gt, d / "KITTI_00_SPTAM.txt", kitti, "none", 10, "m").rte_stats.rmse,
                      0.27607109043606004));
}

struct ScaredExpected {
  int sequence;
  const char *scale, *ate_rmse, *ate_std, *rte_rmse, *rte_std, *rre_rmse, *rre_std;
  const char *snippet_mean, *snippet_std;
};

void PrintTo(const ScaredExpected& x, std::ostream* os) { *os << "sequence " << x.sequence; }

class ScaredConformance : public ::testing::TestWithParam<ScaredExpected> {};

TEST_P(ScaredConformance, EvoAndSnippetFigures) {
  BODYSLAM_REQUIRE_SHARED(shared);
  const ScaredExpected& x = GetParam();
  const fs::path d = shared / "data/scared_poses";
  const auto gt = d / Str("derived_gt_abs_kitti_sequence", x.sequence, ".txt");
  const auto est = d / Str("derived_pred_abs_kitti_sequence", x.sequence, ".txt");
  const auto r = Evaluate(gt, est, io::TrajectoryFormat::kKitti, "sim3");
  EXPECT_TRUE(MatchesPrinted(r.scale, x.scale));
  EXPECT_TRUE(MatchesPrinted(r.ate_stats.rmse, x.ate_rmse));
  EXPECT_TRUE(MatchesPrinted(r.ate_stats.std, x.ate_std));
  EXPECT_TRUE(MatchesPrinted(r.rte_stats.rmse, x.rte_rmse));
  EXPECT_TRUE(MatchesPrinted(r.rte_stats.std, x.rte_std));
  EXPECT_TRUE(MatchesPrinted(r.rre_stats.rmse, x.rre_rmse));
  EXPECT_TRUE(MatchesPrinted(r.rre_stats.std, x.rre_std));

  const SnippetResult s = SnippetAte(io::ReadKittiTrajectory(gt), io::ReadKittiTrajectory(est), 5);
  const ErrorStats st = ComputeStats(s.ate);
  EXPECT_TRUE(MatchesPrinted(st.mean, x.snippet_mean));
  EXPECT_TRUE(MatchesPrinted(st.std, x.snippet_std));
}

INSTANTIATE_TEST_SUITE_P(
    ExpectedMd, ScaredConformance,
    ::testing::Values(ScaredExpected{1, "230.4735", "1.337691", "0.470734", "0.164278", "0.110750",
                                     "0.130523", "0.077845", "0.0776", "0.0536"},
                      ScaredExpected{2, "250.9336", "2.882572", "1.267377", "0.109521", "0.060324",
                                     "0.133563", "0.080500", "0.0487", "0.0285"}),
    [](const ::testing::TestParamInfo<ScaredExpected>& info) {
      return "Sequence" + std::to_string(info.param.sequence);
    });

}  // namespace
}  // namespace bodyslam::eval
