// Cross-check against evo itself: tests/eval/data/evo_random/ holds random trajectory pairs (TUM)
// and the numbers evo's own code computed for them (evo_results.json, written by
// scripts/evo_crosscheck.py; see the README there). Every number -- association indices,
// alignment (scale, rotation, translation), RPE pair indices, and rmse / mean / median / std /
// min / max / sse and count of APE and RPE for translation, rotation angle (deg) and full
// transformation, for align none / se3 / sim3 and RPE deltas in frames and metres (pairs from
// the estimate or the reference) -- must agree to 1e-6 relative (1e-9 absolute near zero).
// Where evo refused (no association, a degenerate alignment, an RPE delta with no pairs), we must
// refuse too.
#include <gtest/gtest.h>

#include <cmath>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "bodyslam/core/error.h"
#include "bodyslam/core/file_util.h"
#include "bodyslam/eval/error_stats.h"
#include "bodyslam/eval/trajectory_metrics.h"
#include "bodyslam/io/trajectory.h"
#include "support/test_support.h"

namespace bodyslam::eval {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr double kRelTol = 1e-6;
constexpr double kAbsTol = 1e-9;

fs::path DataDir() { return testing::SourceDir() / "tests/eval/data/evo_random"; }

json LoadResults() { return json::parse(ReadFileToString(DataDir() / "evo_results.json")); }

::testing::AssertionResult Agrees(const std::string& where, double ours, double evo) {
  const double diff = std::abs(ours - evo);
  if (diff <= std::max(kRelTol * std::abs(evo), kAbsTol)) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure()
         << where << ": ours " << std::setprecision(17) << ours << " vs evo " << evo << " (diff "
         << diff << ", rel " << (evo != 0 ? diff / std::abs(evo) : INFINITY) << ")";
}

// Every statistic evo's PE.get_all_statistics returns, and the number of errors.
void ExpectStats(const std::string& where, const std::vector<double>& errors, const json& evo) {
  ASSERT_EQ(errors.size(), evo.at("n").get<size_t>()) << where << ": number of errors";
  const ErrorStats s = ComputeStats(errors);
  EXPECT_TRUE(Agrees(where + " rmse", s.rmse, evo.at("rmse")));
  EXPECT_TRUE(Agrees(where + " mean", s.mean, evo.at("mean")));
  EXPECT_TRUE(Agrees(where + " median", s.median, evo.at("median")));
  EXPECT_TRUE(Agrees(where + " std", s.std, evo.at("std")));
  EXPECT_TRUE(Agrees(where + " min", s.min, evo.at("min")));
  EXPECT_TRUE(Agrees(where + " max", s.max, evo.at("max")));
  EXPECT_TRUE(Agrees(where + " sse", s.sse, evo.at("sse")));
}

// evo's lie_algebra.se3_inverse / relative_se3.
Eigen::Matrix4d InverseSe3(const Eigen::Matrix4d& p) {
  Eigen::Matrix4d inv = Eigen::Matrix4d::Identity();
  inv.topLeftCorner<3, 3>() = p.topLeftCorner<3, 3>().transpose();
  inv.topRightCorner<3, 1>() = -inv.topLeftCorner<3, 3>() * p.topRightCorner<3, 1>();
  return inv;
}

// evo's PoseRelation.full_transformation is not part of our API; it is computed here from the
// aligned poses our library returns (so it checks the full aligned pose, rotation included):
// APE: |inv(P_k) Q_k - I|_F; RPE: |inv(inv(Q_i) Q_j) inv(P_i) P_j - I|_F.
std::vector<double> ApeFull(const TrajectoryEvalResult& r) {
  std::vector<double> e;
  for (size_t k = 0; k < r.ref.size(); ++k) {
    const Eigen::Matrix4d E =
        InverseSe3(r.est_aligned[k].world_from_cam.matrix()) * r.ref[k].world_from_cam.matrix();
    e.push_back((E - Eigen::Matrix4d::Identity()).norm());
  }
  return e;
}

std::vector<double> RpeFull(const TrajectoryEvalResult& r) {
  std::vector<double> e;
  for (const auto& [i, j] : r.rpe_pairs) {
    const Eigen::Matrix4d q =
        InverseSe3(r.ref[i].world_from_cam.matrix()) * r.ref[j].world_from_cam.matrix();
    const Eigen::Matrix4d p = InverseSe3(r.est_aligned[i].world_from_cam.matrix()) *
                              r.est_aligned[j].world_from_cam.matrix();
    e.push_back((InverseSe3(q) * p - Eigen::Matrix4d::Identity()).norm());
  }
  return e;
}

std::string RpeName(const json& cfg) {
  std::ostringstream s;
  s << "RPE delta " << cfg.at("delta").get<double>() << " "
    << cfg.at("delta_unit").get<std::string>()
    << (cfg.at("pairs_from_reference").get<bool>() ? " (pairs from ref)" : "");
  return s.str();
}

void CheckPair(const json& pair) {
  const std::string name = pair.at("name");
  const io::Trajectory gt = io::ReadTumTrajectory(DataDir() / pair.at("gt").get<std::string>());
  const io::Trajectory est = io::ReadTumTrajectory(DataDir() / pair.at("est").get<std::string>());
  const double max_diff = pair.at("max_diff");
  const double t_offset = pair.at("t_offset");

  if (pair.contains("evo_error")) {  // evo found no association: we must refuse too
    EXPECT_THROW(AssociateTrajectories(gt, est, max_diff, t_offset), Error)
        << name << ": evo refused (" << pair.at("evo_error").get<std::string>() << ")";
    EXPECT_THROW(EvaluateTrajectory(gt, est, TrajectoryEvalOptions{}), Error) << name;
    return;
  }
  // Association: the same index pairs, in the same order (duplicates included).
  const json& assoc = pair.at("assoc");
  const auto pairs = AssociateTrajectories(gt, est, max_diff, t_offset);
  ASSERT_EQ(pairs.size(), assoc.at("n").get<size_t>()) << name << ": associated poses";
  const auto ref_idx = assoc.at("ref_idx").get<std::vector<size_t>>();
  const auto est_idx = assoc.at("est_idx").get<std::vector<size_t>>();
  for (size_t k = 0; k < pairs.size(); ++k) {
    ASSERT_EQ(pairs[k].first, ref_idx[k]) << name << ": association pair " << k << " (ref)";
    ASSERT_EQ(pairs[k].second, est_idx[k]) << name << ": association pair " << k << " (est)";
  }

  for (const std::string align : {"none", "se3", "sim3"}) {
    const json& a = pair.at("aligns").at(align);
    if (a.contains("evo_error")) {  // evo refused to align (degenerate covariance)
      TrajectoryEvalOptions o;
      o.align = ValueOf(align, kAlignmentNames, "align");
      o.max_diff = max_diff;
      o.time_offset = t_offset;
      EXPECT_THROW(EvaluateTrajectory(gt, est, o), Error)
          << name << " / align " << align << ": evo refused ("
          << a.at("evo_error").get<std::string>() << ")";
      continue;
    }
    for (const json& cfg : a.at("rpe")) {
      const std::string where = name + " / align " + align + " / " + RpeName(cfg);
      TrajectoryEvalOptions o;
      o.align = ValueOf(align, kAlignmentNames, "align");
      o.max_diff = max_diff;
      o.time_offset = t_offset;
      o.delta = cfg.at("delta");
      o.delta_unit =
          ValueOf(cfg.at("delta_unit").get<std::string>(), kDeltaUnitNames, "delta_unit");
      o.pairs_from_reference = cfg.at("pairs_from_reference");
      if (cfg.contains("evo_error")) {
        EXPECT_THROW(EvaluateTrajectory(gt, est, o), Error)
            << where << ": evo refused (" << cfg.at("evo_error").get<std::string>() << ")";
        continue;
      }
      TrajectoryEvalResult r;
      try {
        r = EvaluateTrajectory(gt, est, o);
      } catch (const std::exception& e) {
        ADD_FAILURE() << where << ": we threw, evo did not: " << e.what();
        continue;
      }
      ASSERT_EQ(r.pairs, assoc.at("n").get<size_t>()) << where;

      if (align != "none") {
        EXPECT_TRUE(Agrees(where + " alignment scale", r.scale, a.at("scale")));
        const auto rot = a.at("rotation").get<std::vector<double>>();
        const auto tra = a.at("translation").get<std::vector<double>>();
        for (int row = 0; row < 3; ++row) {
          for (int col = 0; col < 3; ++col) {
            EXPECT_TRUE(Agrees(Str(where, " alignment R(", row, ",", col, ")"),
                               r.alignment.rotation(row, col), rot[3 * row + col]));
          }
          EXPECT_TRUE(Agrees(Str(where, " alignment t(", row, ")"), r.alignment.translation(row),
                             tra[row]));
        }
      } else {
        EXPECT_EQ(r.scale, 1.0) << where;
      }

      const json& ape = a.at("ape");
      ExpectStats(where + " / APE translation_part", r.ate, ape.at("translation_part"));
      ExpectStats(where + " / APE rotation_angle_deg", r.ape_rot_deg, ape.at("rotation_angle_deg"));
      ExpectStats(where + " / APE full_transformation", ApeFull(r), ape.at("full_transformation"));

      if (cfg.contains("pairs")) {
        const auto flat = cfg.at("pairs").get<std::vector<size_t>>();
        ASSERT_EQ(r.rpe_pairs.size() * 2, flat.size()) << where << ": RPE pairs";
        for (size_t k = 0; k < r.rpe_pairs.size(); ++k) {
          ASSERT_EQ(r.rpe_pairs[k].first, flat[2 * k]) << where << ": RPE pair " << k;
          ASSERT_EQ(r.rpe_pairs[k].second, flat[2 * k + 1]) << where << ": RPE pair " << k;
        }
      } else {
        ASSERT_EQ(r.rpe_pairs.size(), cfg.at("num_pairs").get<size_t>()) << where << ": RPE pairs";
      }
      ExpectStats(where + " / translation_part", r.rte, cfg.at("translation_part"));
      ExpectStats(where + " / rotation_angle_deg", r.rre_deg, cfg.at("rotation_angle_deg"));
      ExpectStats(where + " / full_transformation", RpeFull(r), cfg.at("full_transformation"));
    }
  }
}

// The data are there and cover what they claim (so the cross-check cannot pass vacuously).
TEST(EvoCrosscheck, DataCoverTheCases) {
  const json results = LoadResults();
  const json& pairs = results.at("pairs");
  ASSERT_GE(pairs.size(), 30u);
  std::set<std::string> kinds;
  size_t refusals = 0, metre_configs = 0, from_reference = 0, duplicates = 0, offsets = 0;
  size_t align_refusals = 0;
  size_t sync_refusals = 0;
  for (const json& p : pairs) {
    kinds.insert(p.at("kind").get<std::string>());
    if (p.contains("evo_error")) {
      ++sync_refusals;
      continue;
    }
    const auto ref_idx = p.at("assoc").at("ref_idx").get<std::vector<size_t>>();
    if (std::set<size_t>(ref_idx.begin(), ref_idx.end()).size() < ref_idx.size()) ++duplicates;
    if (p.at("t_offset").get<double>() != 0.0) ++offsets;
    if (p.at("aligns").at("sim3").contains("evo_error")) {
      ++align_refusals;
      continue;
    }
    for (const json& cfg : p.at("aligns").at("sim3").at("rpe")) {
      if (cfg.contains("evo_error")) ++refusals;
      if (cfg.at("delta_unit") == "m") ++metre_configs;
      if (cfg.at("pairs_from_reference").get<bool>()) ++from_reference;
    }
  }
  EXPECT_GE(kinds.size(), 12u);
  EXPECT_GE(duplicates, 1u) << "no pair where evo matches one pose twice";
  EXPECT_GE(offsets, 1u) << "no pair with a time offset";
  EXPECT_GE(refusals, 1u) << "no pair where evo refuses an RPE delta";
  EXPECT_GE(align_refusals, 1u) << "no pair where evo refuses to align";
  EXPECT_GE(sync_refusals, 1u) << "no pair where evo refuses to associate";
  EXPECT_GE(results.at("rotations").size(), 100u);
  EXPECT_GE(metre_configs, 30u);
  EXPECT_GE(from_reference, 30u);
}

// EvoRotationAngle vs evo's lie_algebra.so3_log_angle(R, degrees=True) (scipy's from_matrix +
// as_rotvec) near 0 and 180 deg, on every branch, and slightly off SO(3).
TEST(EvoCrosscheck, RotationAngleAgreesWithEvo) {
  const json results = LoadResults();
  size_t k = 0;
  for (const json& probe : results.at("rotations")) {
    const auto v = probe.at("R").get<std::vector<double>>();
    Eigen::Matrix3d R;
    for (int i = 0; i < 9; ++i) R(i / 3, i % 3) = v[i];
    const double ours = std::abs(EvoRotationAngle(R)) * 180.0 / M_PI;
    EXPECT_TRUE(Agrees(Str("rotation probe ", k, " (evo ", probe.at("deg").get<double>(), " deg)"),
                       ours, probe.at("deg")));
    ++k;
  }
}

TEST(EvoCrosscheck, EveryNumberAgreesWithEvo) {
  const json results = LoadResults();
  for (const json& pair : results.at("pairs")) {
    SCOPED_TRACE(pair.at("name").get<std::string>());
    CheckPair(pair);
  }
}

}  // namespace
}  // namespace bodyslam::eval
