// Trajectory metrics with evo's definitions (MichaelGrupp/evo: core/sync.py, core/metrics.py,
// core/filters.py, core/trajectory.py), and the 5-frame-snippet ATE of SfMLearner /
// monodepth2 / AF-SfMLearner / EndoDAC (`evaluate_pose.py`: dump_xyz + compute_ate).
//
// Conventions: `ref` is the ground truth, `est` the estimate, both world_from_cam.
#pragma once

#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include "bodyslam/core/options.h"
#include "bodyslam/eval/error_stats.h"
#include "bodyslam/geometry/sim3.h"
#include "bodyslam/io/trajectory.h"

namespace bodyslam::eval {

// Rotation angle in radians, in [0, pi], computed exactly as evo >= 1.13 does it
// (lie_algebra.so3_log_angle = |scipy Rotation.from_matrix(R).as_rotvec()|): the quaternion by
// scipy's Shepperd-style branch choice (largest of the diagonal and the trace), normalised, then
// 2 atan2(|v|, |w|) with scipy's rotvec scale series. Unlike arccos((trace - 1) / 2) it is accurate
// for small angles and for slightly non-orthonormal matrices (KITTI files, chained poses), which
// changes printed RPE digits.
double EvoRotationAngle(const Eigen::Matrix3d& R);

// Index pairs (ref index, est index) of evo's sync.associate_trajectories: every pose of the
// trajectory with FEWER poses (ref when the counts are equal) is paired with the pose of the other
// whose timestamp (+ offset for est) is nearest (first on ties), kept when |dt| <= max_diff.
// Duplicate matches are kept, as evo keeps them. Throws Error when nothing associates.
std::vector<std::pair<size_t, size_t>> AssociateTrajectories(const io::Trajectory& ref,
                                                             const io::Trajectory& est,
                                                             double max_diff = 0.01,
                                                             double est_time_offset = 0.0);

// Pairs (i, j) of evo's filters: delta frames = ids 0, delta, 2 delta, ... consecutive;
// delta metres = the first index at which the path length accumulated since the last accepted
// index reaches delta, consecutive (filter_pairs_by_path, all_pairs = False).
std::vector<std::pair<size_t, size_t>> PairsByFrames(size_t num_poses, size_t delta);
std::vector<std::pair<size_t, size_t>> PairsByPath(const io::Trajectory& poses, double delta_m);

// Umeyama alignment of the estimate to the reference (evo's -a / -as).
enum class Alignment { kNone, kSe3, kSim3 };
inline constexpr EnumName<Alignment> kAlignmentNames[] = {
    {"none", Alignment::kNone}, {"se3", Alignment::kSe3}, {"sim3", Alignment::kSim3}};
// evo's APE / RPE, or the 5-frame-snippet ATE of SfMLearner / AF-SfMLearner.
enum class Protocol { kEvo, kSnippet5 };
inline constexpr EnumName<Protocol> kProtocolNames[] = {{"evo", Protocol::kEvo},
                                                        {"snippet5", Protocol::kSnippet5}};
// RPE pairs by frame index or by travelled path length (metres).
enum class DeltaUnit { kFrames, kMetres };
inline constexpr EnumName<DeltaUnit> kDeltaUnitNames[] = {{"frames", DeltaUnit::kFrames},
                                                          {"m", DeltaUnit::kMetres}};

struct TrajectoryEvalOptions {
  Alignment align = Alignment::kSim3;
  Protocol protocol = Protocol::kEvo;
  double delta = 1;
  DeltaUnit delta_unit = DeltaUnit::kFrames;
  double max_diff = 0.01;
  double time_offset = 0.0;
  bool pairs_from_reference = false;
  int snippet_length = 5;

  void Visit(OptionVisitor& v);
  void Check() const;
};

// Per-pose and per-pair errors of one evaluation, kept for statistics, plots and JSON.
struct TrajectoryEvalResult {
  Protocol protocol = Protocol::kEvo;
  Alignment align = Alignment::kSim3;
  geometry::Sim3 alignment;         // est -> ref similarity applied (identity for none)
  double scale = 1.0;               // alignment.scale (snippet5: median of the snippet scales)
  size_t pairs = 0;                 // associated poses
  io::Trajectory ref;               // associated reference poses
  io::Trajectory est_aligned;       // associated estimate, aligned
  std::vector<double> ate;          // APE translation per associated pose (snippet5: per snippet)
  std::vector<double> ape_rot_deg;  // APE rotation angle per associated pose
  std::vector<std::pair<size_t, size_t>> rpe_pairs;  // indices into ref / est_aligned
  std::vector<double> rte;                           // RPE translation per pair
  std::vector<double> rre_deg;  // RPE rotation angle per pair (snippet5: per snippet, compute_re)
  std::vector<double> snippet_scales;  // snippet5 only
  ErrorStats ate_stats, ape_rot_stats, rte_stats, rre_stats;
};

// Associates, aligns and computes APE and RPE exactly as evo_ape / evo_rpe do:
//  - association as AssociateTrajectories (ref first);
//  - alignment: Umeyama on the associated positions (est -> ref); sim3 scales the estimate's
//    positions first and then applies the rigid transform (PoseTrajectory3D.align);
//  - APE translation |p_est - p_ref|, APE rotation angle of R_ref^T R_est (degrees);
//  - RPE: E = inv(inv(Q_i) Q_j) inv(P_i) P_j with Q = ref, P = aligned est, inverses as
//    [R^T, -R^T t]; pairs from the estimate's poses (evo's default) or the reference's.
// protocol snippet5 replaces ate / rre_deg with the per-snippet figures (SnippetAte) while APE
// rotation and RPE translation stay evo's (with the requested alignment).
// Throws Error naming the problem (no association, too few poses for the alignment, no pairs).
TrajectoryEvalResult EvaluateTrajectory(const io::Trajectory& ref, const io::Trajectory& est,
                                        const TrajectoryEvalOptions& options);

// The snippet protocol of SfMLearner as AF-SfMLearner / EndoDAC run it on relative poses:
// rel_k = inv(A_k) A_{k+1} (prev_from_cur) of consecutive associated poses; for every start
// i = 0 .. num_rel - 2, the relative poses rel[i : i + length - 1] (fewer at the end) are chained
// from the identity (dump_xyz); the estimate's first point is moved onto the reference's, one
// least-squares scale s = sum(g . p) / sum(p . p) is applied, and the snippet error is
// sqrt(sum |s p - g|^2) / points (compute_ate: not an RMSE, as the peers compute it).
// `re_deg` is compute_re in degrees: mean over the snippet's points of the angle of
// R_pred R_gt^-1 (atan2 of the skew part and trace - 1).
struct SnippetResult {
  std::vector<double> ate;
  std::vector<double> re_deg;
  std::vector<double> scales;
};
SnippetResult SnippetAte(const io::Trajectory& ref, const io::Trajectory& est, int length = 5);

}  // namespace bodyslam::eval
