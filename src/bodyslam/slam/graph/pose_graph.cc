// Ceres (and glog through it) are included only here: see pose_graph.h.
#include "bodyslam/slam/graph/pose_graph.h"

#include <ceres/ceres.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <cmath>
#include <iterator>
#include <optional>
#include <unordered_map>

#include "bodyslam/core/error.h"
#include "bodyslam/core/timer.h"
#include "bodyslam/geometry/rotation.h"

namespace bodyslam::slam {

void PoseGraphOptions::Visit(OptionVisitor& v) {
  v.Field("max_iterations", max_iterations, "Levenberg-Marquardt iterations per optimisation.");
  v.Enum("loop_loss", loop_loss, kLoopLossNames, "Robust loss on loop edges.");
  v.Field("loop_loss_scale", loop_loss_scale,
          "Scale of the loop loss, in standard deviations of the loop-vs-odometry discrepancy.\n"
          "Large by default: odometry covariances rarely account for systematic drift (monocular\n"
          "scale drift), and a verified loop that closes such drift must keep its pull.");
  v.Field("loop_gate_chi2", loop_gate_chi2,
          "Chi-square (6 dof) gate of a loop against the odometry chain (0 = no gate).\n"
          "22.46 would be 99.9% for calibrated covariances; lenient for the same reason as\n"
          "loop_loss_scale: in the tests a genuine loop closing a 3%-per-step drift has chi2 133,\n"
          "a loop to a place 10 cm away 30000.");
  v.Field("window", window,
          "Sliding window: periodic optimisations free only the newest this many keyframes\n"
          "(0 = the whole graph every time; OptimizeScope::kWindow). Older poses with an edge\n"
          "into the window are held constant, edges among older poses are left out, so a\n"
          "periodic optimisation costs the same at frame 500 and at frame 50,000. Loop closures\n"
          "always optimise the whole graph.");
  v.Field("min_translation_sigma", min_translation_sigma,
          "Translation std floor (metres) added before inverting an edge covariance\n"
          "(InformationFromCovariance).");
  v.Field("min_rotation_sigma_deg", min_rotation_sigma_deg,
          "Rotation std floor (degrees) added before inverting an edge covariance.");
  v.Field("num_threads", num_threads, "Ceres threads.");
}

void PoseGraphOptions::Check() const {
  CHECK_OPTION_GE(max_iterations, 1);
  CHECK_OPTION_GT(loop_loss_scale, 0);
  CheckOption(loop_gate_chi2 >= 0, "loop_gate_chi2", "must be >= 0 (0 = no gate)");
  CheckOption(window >= 0, "window", Str("must be >= 0 (0 = the whole graph), got ", window));
  CHECK_OPTION_GE(min_translation_sigma, 0);
  CHECK_OPTION_GE(min_rotation_sigma_deg, 0);
  CHECK_OPTION_GE(num_threads, 1);
}

std::string PoseGraphSummary::Report() const {
  return Str("pose graph: ", poses, " poses, ", edges, " edges (", loop_edges, " loop, ",
             loop_edges_rejected, " rejected by the gate), gauge pose ", gauge_id, "; cost ",
             initial_cost, " -> ", final_cost, " in ", iterations, " iterations, ", seconds * 1e3,
             " ms; ", usable ? "usable" : "NOT usable", "; ceres: ", ceres_report);
}

namespace {

struct PoseData {
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
};

PoseData ToData(const geometry::Pose3& pose) {
  PoseData d;
  d.p = pose.translation();
  d.q = Eigen::Quaterniond(geometry::ProjectToSO3(pose.linear())).normalized();
  return d;
}

geometry::Pose3 FromData(const PoseData& d) {
  return geometry::MakePose(d.q.normalized().toRotationMatrix(), d.p);
}

// The residual of pose_graph.h, as in Ceres's pose_graph_3d PoseGraph3dErrorTerm.
class RelativePoseError {
 public:
  RelativePoseError(const PoseData& a_from_b, const Eigen::Matrix<double, 6, 6>& sqrt_information)
      : measured_(a_from_b), sqrt_information_(sqrt_information) {}

  template <typename T>
  bool operator()(const T* const p_a_ptr, const T* const q_a_ptr, const T* const p_b_ptr,
                  const T* const q_b_ptr, T* residuals_ptr) const {
    Eigen::Map<const Eigen::Matrix<T, 3, 1>> p_a(p_a_ptr);
    Eigen::Map<const Eigen::Quaternion<T>> q_a(q_a_ptr);
    Eigen::Map<const Eigen::Matrix<T, 3, 1>> p_b(p_b_ptr);
    Eigen::Map<const Eigen::Quaternion<T>> q_b(q_b_ptr);
    const Eigen::Quaternion<T> q_a_inverse = q_a.conjugate();
    const Eigen::Quaternion<T> q_ab_estimated = q_a_inverse * q_b;
    const Eigen::Matrix<T, 3, 1> p_ab_estimated = q_a_inverse * (p_b - p_a);
    const Eigen::Quaternion<T> delta_q =
        measured_.q.template cast<T>() * q_ab_estimated.conjugate();
    Eigen::Map<Eigen::Matrix<T, 6, 1>> residuals(residuals_ptr);
    residuals.template block<3, 1>(0, 0) = p_ab_estimated - measured_.p.template cast<T>();
    residuals.template block<3, 1>(3, 0) = T(2.0) * delta_q.vec();
    residuals.applyOnTheLeft(sqrt_information_.template cast<T>());
    return true;
  }

  static ceres::CostFunction* Create(const PoseData& a_from_b,
                                     const Eigen::Matrix<double, 6, 6>& sqrt_information) {
    return new ceres::AutoDiffCostFunction<RelativePoseError, 6, 3, 4, 3, 4>(
        new RelativePoseError(a_from_b, sqrt_information));
  }

  EIGEN_MAKE_ALIGNED_OPERATOR_NEW

 private:
  const PoseData measured_;
  const Eigen::Matrix<double, 6, 6> sqrt_information_;
};

Matrix6d CovarianceOf(const Matrix6d& information) {
  // A merely semi-definite information (a direction without a measurement) gets a huge variance.
  const Eigen::SelfAdjointEigenSolver<Matrix6d> eig(information);
  const Eigen::Matrix<double, 6, 1> inv =
      eig.eigenvalues().unaryExpr([](double l) { return l > 1e-300 ? 1.0 / l : 1e300; });
  return eig.eigenvectors() * inv.asDiagonal() * eig.eigenvectors().transpose();
}

// The discrepancy of pose_graph.h's residual (before whitening) between a measured a_from_b and
// another estimate of it.
Eigen::Matrix<double, 6, 1> Discrepancy(const geometry::Pose3& measured,
                                        const geometry::Pose3& other) {
  Eigen::Matrix<double, 6, 1> d;
  d.head<3>() = other.translation() - measured.translation();
  d.tail<3>() = geometry::LogSO3(measured.linear() * other.linear().transpose());
  return d;
}

}  // namespace

struct PoseGraph::Impl {
  std::map<int, PoseData> poses;  // std::map: stable addresses for Ceres's parameter blocks
  std::vector<PoseGraphEdge> edges;
  int loop_edges = 0;
  // Odometry edges (indices into `edges`) by the pose ids they join.
  std::unordered_map<int, std::vector<size_t>> odometry_at;
  // Per edge: a loop's chi2 and loss scale against its odometry chain, computed once (edges never
  // change; a loop without a chain yet is looked at again at the next optimisation).
  struct LoopGate {
    double chi2 = -1;
    double scale_factor = 1;  // sqrt(lambda_max) of pose_graph.h
  };
  std::vector<std::optional<LoopGate>> gates;

  // The odometry chain from `from` to `to` (following odometry edges forwards or backwards,
  // ids moving monotonically towards `to`), composed with its covariance; false when none.
  bool Chain(int from, int to, EdgeCovarianceAccumulator& acc) const {
    acc.Reset();
    int cur = from;
    const int dir = to > from ? 1 : -1;
    while (cur != to) {
      const PoseGraphEdge* step = nullptr;
      bool forward = true;
      const auto at = odometry_at.find(cur);
      if (at == odometry_at.end()) return false;
      for (const size_t index : at->second) {
        const PoseGraphEdge& e = edges[index];
        if (e.from == cur && (e.to - cur) * dir > 0 && (to - e.to) * dir >= 0) {
          step = &e, forward = true;
          break;
        }
        if (e.to == cur && (e.from - cur) * dir > 0 && (to - e.from) * dir >= 0) {
          step = &e, forward = false;
          break;
        }
      }
      if (!step) return false;
      const Matrix6d cov = CovarianceOf(step->information);
      if (forward) {
        acc.Add(step->from_from_to, cov);
        cur = step->to;
      } else {
        // The inverse measurement (R^T, p' = -R^T p); its covariance in the reversed
        // convention, to first order: dp' = -R^T dp + [p']x R^T dtheta, dtheta' = -R^T dtheta.
        const geometry::Pose3 inv = geometry::InversePose(step->from_from_to);
        Matrix6d J = Matrix6d::Zero();
        const Eigen::Matrix3d Rt = step->from_from_to.linear().transpose();
        J.topLeftCorner<3, 3>() = -Rt;
        J.topRightCorner<3, 3>() = geometry::Skew(inv.translation()) * Rt;
        J.bottomRightCorner<3, 3>() = -Rt;
        acc.Add(inv, J * cov * J.transpose());
        cur = step->from;
      }
    }
    return true;
  }

  PoseData& Get(int id, const char* what) {
    auto it = poses.find(id);
    if (it == poses.end()) throw Error(Str("pose graph: ", what, ": unknown pose id ", id));
    return it->second;
  }
};

PoseGraph::PoseGraph() : impl_(std::make_unique<Impl>()) {}
PoseGraph::~PoseGraph() = default;
PoseGraph::PoseGraph(PoseGraph&&) noexcept = default;
PoseGraph& PoseGraph::operator=(PoseGraph&&) noexcept = default;

void PoseGraph::AddPose(int id, const geometry::Pose3& world_from_cam) {
  if (impl_->poses.count(id)) throw Error(Str("pose graph: pose id ", id, " added twice"));
  if (!world_from_cam.matrix().allFinite())
    throw Error(Str("pose graph: pose ", id, " is not finite"));
  impl_->poses.emplace(id, ToData(world_from_cam));
}

void PoseGraph::SetPose(int id, const geometry::Pose3& world_from_cam) {
  impl_->Get(id, "SetPose") = ToData(world_from_cam);
}

bool PoseGraph::HasPose(int id) const { return impl_->poses.count(id) > 0; }

geometry::Pose3 PoseGraph::Pose(int id) const { return FromData(impl_->Get(id, "Pose")); }

std::map<int, geometry::Pose3> PoseGraph::Poses() const {
  std::map<int, geometry::Pose3> out;
  for (const auto& [id, d] : impl_->poses) out.emplace(id, FromData(d));
  return out;
}

void PoseGraph::AddEdge(const PoseGraphEdge& e) {
  impl_->Get(e.from, "AddEdge (from)");
  impl_->Get(e.to, "AddEdge (to)");
  if (e.from == e.to) throw Error(Str("pose graph: edge from pose ", e.from, " to itself"));
  if (!e.information.allFinite() || !e.from_from_to.matrix().allFinite())
    throw Error(Str("pose graph: edge ", e.from, " -> ", e.to, " is not finite"));
  if ((e.information - e.information.transpose()).norm() > 1e-9 * (1 + e.information.norm()))
    throw Error(Str("pose graph: information of edge ", e.from, " -> ", e.to, " is not symmetric"));
  const Eigen::SelfAdjointEigenSolver<Matrix6d> eig(e.information);
  if (eig.eigenvalues().minCoeff() < -1e-9 * eig.eigenvalues().cwiseAbs().maxCoeff())
    throw Error(Str("pose graph: information of edge ", e.from, " -> ", e.to,
                    " is not positive semi-definite"));
  impl_->edges.push_back(e);
  impl_->gates.emplace_back();
  if (e.kind == EdgeKind::kLoop) ++impl_->loop_edges;
  if (e.kind == EdgeKind::kOdometry) {
    impl_->odometry_at[e.from].push_back(impl_->edges.size() - 1);
    impl_->odometry_at[e.to].push_back(impl_->edges.size() - 1);
  }
}

const std::vector<PoseGraphEdge>& PoseGraph::edges() const { return impl_->edges; }
int PoseGraph::num_poses() const { return static_cast<int>(impl_->poses.size()); }
int PoseGraph::num_edges() const { return static_cast<int>(impl_->edges.size()); }
int PoseGraph::num_loop_edges() const { return impl_->loop_edges; }

PoseGraphSummary PoseGraph::Optimize(const PoseGraphOptions& options, OptimizeScope scope) {
  options.Check();
  Stopwatch watch;
  PoseGraphSummary s;
  s.poses = num_poses();
  s.edges = num_edges();
  s.loop_edges = num_loop_edges();
  if (!impl_->poses.empty()) s.gauge_id = impl_->poses.begin()->first;
  if (impl_->poses.size() < 2 || impl_->edges.empty()) {
    s.usable = true;
    s.ceres_report = "nothing to optimise";
    s.seconds = watch.Seconds();
    return s;
  }

  // Poses with an id below first_free stay where they are; edges among them are left out.
  int first_free = impl_->poses.begin()->first;
  if (scope == OptimizeScope::kWindow && options.window > 0 &&
      impl_->poses.size() > static_cast<size_t>(options.window))
    first_free = std::prev(impl_->poses.end(), options.window)->first;
  s.first_free_id = first_free;

  ceres::Problem problem;  // owns the cost functions, losses and the manifold given to it
  ceres::Manifold* quaternion_manifold = new ceres::EigenQuaternionManifold;
  for (size_t index = 0; index < impl_->edges.size(); ++index) {
    const PoseGraphEdge& e = impl_->edges[index];
    if (e.from < first_free && e.to < first_free) continue;
    PoseData& pa = impl_->Get(e.from, "Optimize");
    PoseData& pb = impl_->Get(e.to, "Optimize");
    ceres::LossFunction* loss = nullptr;
    if (e.kind == EdgeKind::kLoop) {
      std::optional<Impl::LoopGate>& gate = impl_->gates[index];
      if (!gate) {
        EdgeCovarianceAccumulator chain;
        if (impl_->Chain(e.from, e.to, chain)) {
          Impl::LoopGate g;
          const Matrix6d loop_cov = CovarianceOf(e.information);
          const Matrix6d total = chain.covariance() + loop_cov;
          const Eigen::Matrix<double, 6, 1> d = Discrepancy(e.from_from_to, chain.kf_from_cur());
          g.chi2 = d.dot(total.ldlt().solve(d));
          // lambda_max(L^T total L) with L L^T = information = loop_cov^-1.
          const Eigen::LLT<Matrix6d> info_llt(e.information);
          if (info_llt.info() == Eigen::Success) {
            const Matrix6d L = info_llt.matrixL();
            const Eigen::SelfAdjointEigenSolver<Matrix6d> eig(L.transpose() * total * L);
            g.scale_factor = std::sqrt(std::max(eig.eigenvalues().maxCoeff(), 1.0));
          }
          gate = g;  // a chain was found: final (without one: no gate, looked at again next time)
        }
      }
      const double chi2 = gate ? gate->chi2 : -1;
      s.loop_chi2.push_back(chi2);
      const double scale = options.loop_loss_scale * (gate ? gate->scale_factor : 1.0);
      if (options.loop_gate_chi2 > 0 && chi2 > options.loop_gate_chi2) {
        ++s.loop_edges_rejected;
        continue;
      }
      switch (options.loop_loss) {
        case LoopLoss::kNone:
          break;
        case LoopLoss::kHuber:
          loss = new ceres::HuberLoss(scale);
          break;
        case LoopLoss::kCauchy:
          loss = new ceres::CauchyLoss(scale);
          break;
      }
    }
    // Upper Cholesky factor of the information; for a merely semi-definite one,
    // diag(sqrt(lambda)) V^T, which has the same product S^T S.
    Matrix6d sqrt_info;
    const Eigen::LLT<Matrix6d> llt(e.information);
    if (llt.info() == Eigen::Success) {
      sqrt_info = llt.matrixL().transpose();
    } else {
      const Eigen::SelfAdjointEigenSolver<Matrix6d> eig(e.information);
      sqrt_info =
          eig.eigenvalues().cwiseMax(0.0).cwiseSqrt().asDiagonal() * eig.eigenvectors().transpose();
    }
    ceres::CostFunction* cost = RelativePoseError::Create(ToData(e.from_from_to), sqrt_info);
    problem.AddResidualBlock(cost, loss, pa.p.data(), pa.q.coeffs().data(), pb.p.data(),
                             pb.q.coeffs().data());
    problem.SetManifold(pa.q.coeffs().data(), quaternion_manifold);
    problem.SetManifold(pb.q.coeffs().data(), quaternion_manifold);
  }
  if (problem.NumResidualBlocks() == 0) {
    delete quaternion_manifold;  // never handed to the problem
    s.usable = true;
    s.ceres_report = "nothing to optimise (every edge rejected)";
    s.seconds = watch.Seconds();
    return s;
  }
  // Gauge: the poses older than the window that take part (a window's edges reach them), or else
  // the first pose (smallest id) that takes part in an edge, stay where they are.
  s.gauge_id = -1;
  for (auto& [id, d] : impl_->poses) {
    if (!problem.HasParameterBlock(d.p.data())) continue;
    if (s.gauge_id >= 0 && id >= first_free) {
      ++s.free_poses;
      continue;
    }
    problem.SetParameterBlockConstant(d.p.data());
    problem.SetParameterBlockConstant(d.q.coeffs().data());
    if (s.gauge_id < 0) s.gauge_id = id;
  }

  ceres::Solver::Options solver;
  solver.max_num_iterations = options.max_iterations;
  solver.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  solver.num_threads = options.num_threads;
  solver.minimizer_progress_to_stdout = false;
  solver.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);

  for (auto& [id, d] : impl_->poses) d.q.normalize();
  s.usable = summary.IsSolutionUsable();
  s.iterations = static_cast<int>(summary.iterations.size());
  s.initial_cost = summary.initial_cost;
  s.final_cost = summary.final_cost;
  s.ceres_report = summary.BriefReport();
  s.seconds = watch.Seconds();
  return s;
}

}  // namespace bodyslam::slam
