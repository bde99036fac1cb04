// A pose graph over keyframes, optimised with Ceres as in Ceres's examples/slam/pose_graph_3d:
// each pose is a translation (3) and an Eigen quaternion (4, on ceres::EigenQuaternionManifold);
// each edge a measured relative pose a_from_b with a 6x6 information matrix. The residual of an
// edge (autodiff) is
//   r = sqrt_info * [p_ab_est - p_ab_meas;  2 vec(q_ab_meas * q_ab_est^-1)],
//   p_ab_est = R_a^T (p_b - p_a),  q_ab_est = q_a^-1 q_b,
// (translation error in a's axes, rotation as a left perturbation in a's axes: the convention of
// edge_covariance.h), sqrt_info the upper Cholesky factor of the information. The first pose
// (smallest id among those with an edge) is held constant: the gauge. Poses are metric (depth gives
// the scale), so no scale gauge is needed.
//
// Loop-closure edges, precisely. A loop i -> j is first checked against the odometry chain
// between i and j (the odometry edges followed from i to j, composed with their covariances,
// edge_covariance.h): with d the 6-vector discrepancy between the loop's and the chain's relative
// pose and Sigma = Sigma_chain + Sigma_loop, chi2 = d^T Sigma^-1 d. A loop with
// chi2 > loop_gate_chi2 is left out of the optimisation (reported as rejected). Accepted loops
// get a robust loss (Cauchy by default) whose scale, in the loop's whitened units, is
//   a = loop_loss_scale * sqrt(lambda_max(Sigma_loop^-1/2 Sigma Sigma_loop^-1/2)),
// i.e. loop_loss_scale standard deviations of the discrepancy the chain allows: a genuine loop
// that closes a drift the odometry covariances account for stays in the quadratic zone, a wrong
// one loses its influence. With no odometry chain between i and j, a = loop_loss_scale and no gate.
// Edges never change, so chi2 and a are computed once per loop edge (at the first optimisation
// that finds its chain) over an index of the odometry edges by pose id.
// Ceres stays out of this header (pimpl).
#pragma once

#include <Eigen/Core>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "bodyslam/core/options.h"
#include "bodyslam/geometry/pose.h"
#include "bodyslam/slam/graph/edge_covariance.h"

namespace bodyslam::slam {

enum class LoopLoss { kNone, kHuber, kCauchy };
inline constexpr EnumName<LoopLoss> kLoopLossNames[] = {
    {"none", LoopLoss::kNone}, {"huber", LoopLoss::kHuber}, {"cauchy", LoopLoss::kCauchy}};

struct PoseGraphOptions {
  int max_iterations = 100;
  LoopLoss loop_loss = LoopLoss::kCauchy;
  double loop_loss_scale = 20.0;
  double loop_gate_chi2 = 200;
  int window = 0;
  double min_translation_sigma = 1e-5;
  double min_rotation_sigma_deg = 0.01;
  int num_threads = 1;

  void Visit(bodyslam::OptionVisitor& v);
  void Check() const;
};

enum class EdgeKind { kOdometry, kLoop };

// What an optimisation covers: the newest PoseGraphOptions::window poses, or every pose.
enum class OptimizeScope { kWindow, kWholeGraph };

struct PoseGraphEdge {
  int from = 0, to = 0;                                        // pose ids
  geometry::Pose3 from_from_to = geometry::Pose3::Identity();  // measured pose of `to` in `from`
  Matrix6d information = Matrix6d::Identity();  // order [translation, rotation], see above
  EdgeKind kind = EdgeKind::kOdometry;
};

struct PoseGraphSummary {
  bool usable = false;  // Ceres's verdict: the solution can be used
  int iterations = 0;
  double initial_cost = 0, final_cost = 0;
  double seconds = 0;
  int poses = 0, edges = 0, loop_edges = 0;
  int loop_edges_rejected = 0;    // loops left out by the gate
  std::vector<double> loop_chi2;  // per loop edge (in edge order): chi2 against its chain, or -1
  int gauge_id = -1;              // the pose held constant (the oldest one held constant)
  int free_poses = 0;             // poses the optimisation could move
  int first_free_id = -1;         // the oldest of them
  std::string ceres_report;       // Ceres's BriefReport()
  // One readable paragraph: sizes, costs, iterations, time, Ceres's report.
  std::string Report() const;
};

class PoseGraph {
 public:
  PoseGraph();
  ~PoseGraph();
  PoseGraph(PoseGraph&&) noexcept;
  PoseGraph& operator=(PoseGraph&&) noexcept;

  // Adds pose `id` with its initial world_from_cam. Throws Error when the id exists.
  void AddPose(int id, const geometry::Pose3& world_from_cam);
  // Replaces the estimate of an existing pose (Error when unknown).
  void SetPose(int id, const geometry::Pose3& world_from_cam);
  bool HasPose(int id) const;
  // The current estimate (after Optimize: the optimised pose). Error when unknown.
  geometry::Pose3 Pose(int id) const;
  std::map<int, geometry::Pose3> Poses() const;

  // Throws Error when an id is unknown, from == to, or the information is not finite / not
  // symmetric positive semi-definite.
  void AddEdge(const PoseGraphEdge& edge);
  const std::vector<PoseGraphEdge>& edges() const;

  int num_poses() const;
  int num_edges() const;
  int num_loop_edges() const;

  // Optimises all poses but the gauge (the smallest id with an edge), or with kWindow (and
  // options.window > 0) the newest options.window poses, the older ones with edges into them held
  // constant (they are the gauge). With no edges it does nothing and returns a summary with usable
  // = true. Throws ConfigError on invalid options.
  PoseGraphSummary Optimize(const PoseGraphOptions& options,
                            OptimizeScope scope = OptimizeScope::kWholeGraph);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace bodyslam::slam
