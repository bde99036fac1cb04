#include "bodyslam/eval/trajectory_metrics.h"

#include <algorithm>
#include <cmath>

#include "bodyslam/core/error.h"
#include "bodyslam/geometry/pose.h"
#include "bodyslam/geometry/umeyama.h"

namespace bodyslam::eval {
namespace {

constexpr double kRadToDeg = 180.0 / M_PI;

// evo's lie_algebra.se3_inverse: [R^T, -R^T t] (also for a slightly non-orthonormal R).
Eigen::Matrix4d InverseSe3(const Eigen::Matrix4d& p) {
  Eigen::Matrix4d inv = Eigen::Matrix4d::Identity();
  const Eigen::Matrix3d r_inv = p.topLeftCorner<3, 3>().transpose();
  inv.topLeftCorner<3, 3>() = r_inv;
  inv.topRightCorner<3, 1>() = -r_inv * p.topRightCorner<3, 1>();
  return inv;
}

// relative_se3(p1, p2) = se3_inverse(p1) p2.
Eigen::Matrix4d RelativeSe3(const Eigen::Matrix4d& p1, const Eigen::Matrix4d& p2) {
  return InverseSe3(p1) * p2;
}

Eigen::Matrix3Xd Positions(const io::Trajectory& traj) {
  Eigen::Matrix3Xd p(3, traj.size());
  for (size_t i = 0; i < traj.size(); ++i) p.col(i) = traj[i].world_from_cam.translation();
  return p;
}

}  // namespace

double EvoRotationAngle(const Eigen::Matrix3d& m) {
  // scipy.spatial.transform.Rotation.from_matrix (scipy 1.4 - 1.10), quaternion (x, y, z, w).
  const double trace = m(0, 0) + m(1, 1) + m(2, 2);
  const double decision[4] = {m(0, 0), m(1, 1), m(2, 2), trace};
  int choice = 0;
  for (int c = 1; c < 4; ++c) {
    if (decision[c] > decision[choice]) choice = c;  // argmax: first maximum wins
  }
  double q[4];
  if (choice != 3) {
    const int i = choice, j = (i + 1) % 3, k = (j + 1) % 3;
    q[i] = 1.0 - trace + 2.0 * m(i, i);
    q[j] = m(j, i) + m(i, j);
    q[k] = m(k, i) + m(i, k);
    q[3] = m(k, j) - m(j, k);
  } else {
    q[0] = m(2, 1) - m(1, 2);
    q[1] = m(0, 2) - m(2, 0);
    q[2] = m(1, 0) - m(0, 1);
    q[3] = 1.0 + trace;
  }
  const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  for (double& c : q) c /= norm;
  // as_rotvec: w >= 0, angle = 2 atan2(|v|, w), rotvec = scale * v.
  if (q[3] < 0) {
    for (double& c : q) c = -c;
  }
  const double vnorm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2]);
  const double angle = 2.0 * std::atan2(vnorm, q[3]);
  double scale;
  if (angle <= 1e-3) {
    const double a2 = angle * angle;
    scale = 2.0 + a2 / 12.0 + 7.0 * a2 * a2 / 2880.0;
  } else {
    scale = angle / std::sin(angle / 2.0);
  }
  const double rx = scale * q[0], ry = scale * q[1], rz = scale * q[2];
  return std::sqrt(rx * rx + ry * ry + rz * rz);
}

std::vector<std::pair<size_t, size_t>> AssociateTrajectories(const io::Trajectory& ref,
                                                             const io::Trajectory& est,
                                                             double max_diff,
                                                             double est_time_offset) {
  // evo: snd_longer = len(est) > len(ref); the shorter one is searched in the longer one, with
  // the offset applied to the longer's stamps when it is est and negated when it is ref.
  const bool est_longer = est.size() > ref.size();
  const io::Trajectory& shorter = est_longer ? ref : est;
  const io::Trajectory& longer = est_longer ? est : ref;
  const double offset = est_longer ? est_time_offset : -est_time_offset;
  std::vector<std::pair<size_t, size_t>> pairs;
  for (size_t i = 0; i < shorter.size(); ++i) {
    const double t = shorter[i].timestamp;
    size_t best = 0;
    double best_diff = INFINITY;
    for (size_t j = 0; j < longer.size(); ++j) {
      const double diff = std::abs((longer[j].timestamp + offset) - t);
      if (diff < best_diff) {  // strict: numpy.argmin keeps the first minimum
        best_diff = diff;
        best = j;
      }
    }
    if (!longer.empty() && best_diff <= max_diff) {
      if (est_longer) {
        pairs.emplace_back(i, best);
      } else {
        pairs.emplace_back(best, i);
      }
    }
  }
  if (pairs.empty()) {
    throw Error(Str("trajectory association: no matching timestamps between the ground truth (",
                    ref.size(), " poses) and the estimate (", est.size(),
                    " poses) with max. time difference ", max_diff, " s and offset ",
                    est_time_offset, " s"));
  }
  return pairs;
}

std::vector<std::pair<size_t, size_t>> PairsByFrames(size_t num_poses, size_t delta) {
  if (delta == 0) throw UsageError("RPE: --delta must be >= 1 frame");
  std::vector<std::pair<size_t, size_t>> pairs;
  for (size_t i = 0; i + delta < num_poses; i += delta) pairs.emplace_back(i, i + delta);
  return pairs;
}

std::vector<std::pair<size_t, size_t>> PairsByPath(const io::Trajectory& poses, double delta_m) {
  std::vector<size_t> ids;
  if (!poses.empty()) {
    Eigen::Vector3d previous = poses.front().world_from_cam.translation();
    double path = 0.0;
    for (size_t i = 0; i < poses.size(); ++i) {
      const Eigen::Vector3d current = poses[i].world_from_cam.translation();
      path += (current - previous).norm();
      previous = current;
      if (path >= delta_m) {
        ids.push_back(i);
        path = 0.0;
      }
    }
  }
  std::vector<std::pair<size_t, size_t>> pairs;
  for (size_t k = 0; k + 1 < ids.size(); ++k) pairs.emplace_back(ids[k], ids[k + 1]);
  return pairs;
}

void TrajectoryEvalOptions::Visit(OptionVisitor& v) {
  v.Enum("align", align, kAlignmentNames,
         "Umeyama alignment of the estimate to the ground truth (sim3 = with scale).");
  v.Enum("protocol", protocol, kProtocolNames,
         "evo's APE/RPE, or the 5-frame-snippet ATE of SfMLearner/AF-SfMLearner.");
  v.Field("delta", delta, "RPE pair distance (in delta_unit).");
  v.Enum("delta_unit", delta_unit, kDeltaUnitNames,
         "RPE pairs by frame index or by travelled path length (metres).");
  v.Field("max_diff", max_diff, "Max. timestamp difference (s) for association.");
  v.Field("time_offset", time_offset,
          "Offset (s) added to the estimate's timestamps before association.");
  v.Field("pairs_from_reference", pairs_from_reference,
          "RPE pairs from the ground truth's path instead of the estimate's (evo "
          "--pairs_from_reference).");
  v.Field("snippet_length", snippet_length, "Poses per snippet for protocol snippet5.");
}

void TrajectoryEvalOptions::Check() const {
  CHECK_OPTION_GT(delta, 0);
  CheckOption(delta_unit != DeltaUnit::kFrames || delta == std::floor(delta), "delta",
              "must be an integer for delta_unit frames");
  CHECK_OPTION_GE(max_diff, 0);
  CHECK_OPTION_GE(snippet_length, 2);
}

SnippetResult SnippetAte(const io::Trajectory& ref, const io::Trajectory& est, int length) {
  if (ref.size() != est.size()) {
    throw Error(Str("snippet ATE: ", ref.size(), " reference vs ", est.size(), " estimated poses"));
  }
  if (ref.size() < 3) throw Error("snippet ATE: needs at least 3 poses");
  if (length < 2) throw UsageError("snippet ATE: snippet length must be >= 2");
  const size_t num_rel = ref.size() - 1;
  std::vector<Eigen::Matrix4d> rel_gt(num_rel), rel_pred(num_rel);
  for (size_t k = 0; k < num_rel; ++k) {
    // np.linalg.inv(A_k) @ A_{k+1}: a general inverse, as the relative poses were formed.
    rel_gt[k] = ref[k].world_from_cam.matrix().inverse() * ref[k + 1].world_from_cam.matrix();
    rel_pred[k] = est[k].world_from_cam.matrix().inverse() * est[k + 1].world_from_cam.matrix();
  }
  SnippetResult result;
  const size_t track = static_cast<size_t>(length) - 1;
  for (size_t i = 0; i + 1 < num_rel; ++i) {
    const size_t end = std::min(num_rel, i + track);
    // dump_xyz / dump_r: chain from the identity.
    std::vector<Eigen::Matrix4d> g(1, Eigen::Matrix4d::Identity()),
        p(1, Eigen::Matrix4d::Identity());
    for (size_t k = i; k < end; ++k) {
      g.push_back(g.back() * rel_gt[k]);
      p.push_back(p.back() * rel_pred[k]);
    }
    const size_t n = g.size();
    // compute_ate: align the first points, least-squares scale.
    const Eigen::Vector3d offset = g[0].topRightCorner<3, 1>() - p[0].topRightCorner<3, 1>();
    double gp = 0, pp = 0;
    std::vector<Eigen::Vector3d> pred(n);
    for (size_t k = 0; k < n; ++k) {
      pred[k] = p[k].topRightCorner<3, 1>() + offset;
      gp += g[k].topRightCorner<3, 1>().dot(pred[k]);
      pp += pred[k].squaredNorm();
    }
    const double s = gp / pp;
    double sq = 0;
    for (size_t k = 0; k < n; ++k) {
      sq += (pred[k] * s - g[k].topRightCorner<3, 1>()).squaredNorm();
    }
    result.ate.push_back(std::sqrt(sq) / static_cast<double>(n));
    result.scales.push_back(s);
    // compute_re(pred_rs, gt_rs): R = pred_k inv(gt_k), angle = atan2(|skew|, trace - 1).
    double re = 0;
    for (size_t k = 0; k < n; ++k) {
      const Eigen::Matrix3d R = p[k].topLeftCorner<3, 3>() * g[k].topLeftCorner<3, 3>().inverse();
      const double sn = std::sqrt((R(0, 1) - R(1, 0)) * (R(0, 1) - R(1, 0)) +
                                  (R(1, 2) - R(2, 1)) * (R(1, 2) - R(2, 1)) +
                                  (R(0, 2) - R(2, 0)) * (R(0, 2) - R(2, 0)));
      const double c = R.trace() - 1.0;
      re += std::atan2(sn, c);
    }
    result.re_deg.push_back(re / static_cast<double>(n) * kRadToDeg);
  }
  return result;
}

TrajectoryEvalResult EvaluateTrajectory(const io::Trajectory& ref, const io::Trajectory& est,
                                        const TrajectoryEvalOptions& options) {
  options.Check();
  TrajectoryEvalResult r;
  r.protocol = options.protocol;
  r.align = options.align;
  const auto assoc = AssociateTrajectories(ref, est, options.max_diff, options.time_offset);
  r.pairs = assoc.size();
  io::Trajectory est_assoc;
  for (const auto& [i, j] : assoc) {
    r.ref.push_back(ref[i]);
    est_assoc.push_back(est[j]);
  }

  // Alignment (evo PoseTrajectory3D.align: umeyama(est positions, ref positions)).
  if (options.align != Alignment::kNone) {
    r.alignment = geometry::Umeyama(Positions(est_assoc), Positions(r.ref),
                                    options.align == Alignment::kSim3);
  }
  r.scale = r.alignment.scale;
  const Eigen::Matrix3d& Ra = r.alignment.rotation;
  const Eigen::Vector3d& ta = r.alignment.translation;
  for (const auto& sp : est_assoc) {
    io::StampedPose aligned = sp;
    if (options.align != Alignment::kNone) {
      // scale(s): t *= s; then transform(se3(R, t)) by left multiplication.
      Eigen::Matrix4d p = sp.world_from_cam.matrix();
      p.topRightCorner<3, 1>() *= r.alignment.scale;
      Eigen::Matrix4d t = Eigen::Matrix4d::Identity();
      t.topLeftCorner<3, 3>() = Ra;
      t.topRightCorner<3, 1>() = ta;
      aligned.world_from_cam.matrix() = t * p;
    }
    r.est_aligned.push_back(aligned);
  }

  // APE.
  for (size_t k = 0; k < r.ref.size(); ++k) {
    const Eigen::Matrix4d& q = r.ref[k].world_from_cam.matrix();
    const Eigen::Matrix4d& p = r.est_aligned[k].world_from_cam.matrix();
    r.ate.push_back((p.topRightCorner<3, 1>() - q.topRightCorner<3, 1>()).norm());
    const Eigen::Matrix4d e = RelativeSe3(q, p);
    r.ape_rot_deg.push_back(std::abs(EvoRotationAngle(e.topLeftCorner<3, 3>())) * kRadToDeg);
  }

  // RPE.
  const io::Trajectory& pair_source = options.pairs_from_reference ? r.ref : r.est_aligned;
  if (options.delta_unit == DeltaUnit::kFrames) {
    r.rpe_pairs = PairsByFrames(r.ref.size(), static_cast<size_t>(options.delta));
  } else {
    r.rpe_pairs = PairsByPath(pair_source, options.delta);
  }
  if (r.rpe_pairs.empty()) {
    throw Error(Str("RPE: delta = ", options.delta, " (",
                    NameOf(options.delta_unit, kDeltaUnitNames), ") produced no pose pairs among ",
                    r.ref.size(), " associated poses"));
  }
  for (const auto& [i, j] : r.rpe_pairs) {
    const Eigen::Matrix4d q_rel =
        RelativeSe3(r.ref[i].world_from_cam.matrix(), r.ref[j].world_from_cam.matrix());
    const Eigen::Matrix4d p_rel = RelativeSe3(r.est_aligned[i].world_from_cam.matrix(),
                                              r.est_aligned[j].world_from_cam.matrix());
    const Eigen::Matrix4d e = RelativeSe3(q_rel, p_rel);
    r.rte.push_back(e.topRightCorner<3, 1>().norm());
    r.rre_deg.push_back(std::abs(EvoRotationAngle(e.topLeftCorner<3, 3>())) * kRadToDeg);
  }

  if (options.protocol == Protocol::kSnippet5) {
    const io::Trajectory est_raw = est_assoc;
    const SnippetResult snippets = SnippetAte(r.ref, est_raw, options.snippet_length);
    r.ate = snippets.ate;
    r.rre_deg = snippets.re_deg;
    r.snippet_scales = snippets.scales;
    std::vector<double> scales = snippets.scales;
    std::sort(scales.begin(), scales.end());
    r.scale = ComputeStats(scales).median;
  }

  r.ate_stats = ComputeStats(r.ate);
  r.ape_rot_stats = ComputeStats(r.ape_rot_deg);
  r.rte_stats = ComputeStats(r.rte);
  r.rre_stats = ComputeStats(r.rre_deg);
  return r;
}

}  // namespace bodyslam::eval
