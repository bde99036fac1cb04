#include "bodyslam/slam/loop/frame_loop.h"

#include <cmath>
#include <cstdio>
#include <map>
#include <optional>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "bodyslam/core/config.h"
#include "bodyslam/core/error.h"
#include "bodyslam/core/file_util.h"
#include "bodyslam/core/log.h"
#include "bodyslam/core/timer.h"
#include "bodyslam/depth/depth_backend.h"
#include "bodyslam/geometry/pose.h"
#include "bodyslam/io/image_io.h"
#include "bodyslam/io/ply.h"
#include "bodyslam/io/sequence.h"
#include "bodyslam/geometry/rotation.h"
#include "bodyslam/slam/filter/rotation_fusion.h"
#include "bodyslam/slam/filter/scale_filter.h"
#include "bodyslam/slam/graph/edge_covariance.h"
#include "bodyslam/slam/graph/keyframes.h"
#include "bodyslam/slam/graph/loop_detector.h"
#include "bodyslam/slam/graph/pose_graph.h"
#include "bodyslam/slam/loop/pose_source.h"
#include "bodyslam/slam/map/preview.h"
#include "bodyslam/slam/map/tsdf_volume.h"
#include "bodyslam/slam/odometry/scale_estimator.h"
#include "bodyslam/models/posenet/torch_runtime.h"

namespace bodyslam::slam {
namespace fs = std::filesystem;
using geometry::Pose3;

namespace {

constexpr double kDegToRad = M_PI / 180.0;

struct LogFileGuard {
  explicit LogFileGuard(const fs::path& path) { log::OpenFile(path); }
  ~LogFileGuard() { log::CloseFile(); }
};

std::string FrameStem(size_t i) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%06zu", i);
  return buf;
}

// Re-throws a failure on frame `i` as an Error naming the frame (unless it already does).
[[noreturn]] void RethrowForFrame(const io::Sequence& seq, size_t i) {
  const std::string name = seq.FrameName(i);
  try {
    throw;
  } catch (const UsageError&) {
    throw;
  } catch (const std::exception& e) {
    const std::string what = e.what();
    if (what.find(name) != std::string::npos) throw Error(what);
    throw Error(Str(name, ": ", what));
  }
}

// A frame fused into the TSDF, kept for re-integration after pose-graph updates.
struct IntegratedFrame {
  size_t frame = 0;
  cv::Mat depth, bgr;
  Pose3 world_from_cam = Pose3::Identity();  // the pose it was integrated with
};

// One row of OUT/steps.csv (output.write_steps).
struct StepRecord {
  Pose3 source = Pose3::Identity();  // the pose source's prev_from_cur (network units)
  std::optional<Pose3> measured;     // the scale estimator's prev_from_cur (metres)
  int inliers = 0;
  double rmse_px = 0;
  Pose3 used = Pose3::Identity();  // M_k as composed (after any rescaling of early frames)
  double scale = 0;                // the filter's scale after the step (ukf), else 0
  bool updated = false;            // the filter applied the measurement
};

void WriteSteps(const fs::path& file, const std::vector<StepRecord>& steps) {
  std::string csv =
      "frame,u_x,u_y,u_z,rnet_x,rnet_y,rnet_z,measured,z_x,z_y,z_z,rmeas_x,rmeas_y,rmeas_z,"
      "inliers,rmse_px,t_x,t_y,t_z,r_x,r_y,r_z,scale,updated\n";
  const auto vec = [](const Eigen::Vector3d& v) {
    char buf[96];
    std::snprintf(buf, sizeof(buf), "%.9g,%.9g,%.9g", v.x(), v.y(), v.z());
    return std::string(buf);
  };
  for (size_t k = 1; k < steps.size(); ++k) {
    const StepRecord& r = steps[k];
    const Pose3 m = r.measured.value_or(Pose3::Identity());
    csv += Str(k, ",", vec(r.source.translation()), ",", vec(geometry::LogSO3(r.source.linear())),
               ",", r.measured ? 1 : 0, ",", vec(m.translation()), ",",
               vec(geometry::LogSO3(m.linear())), ",", r.inliers, ",", r.rmse_px, ",",
               vec(r.used.translation()), ",", vec(geometry::LogSO3(r.used.linear())), ",",
               r.scale, ",", r.updated ? 1 : 0, "\n");
  }
  WriteFileAtomic(file, csv);
}

// Translation covariance of a step that did not come out of the filter (fusion measurement /
// network): the filter's process-noise model, or its nominal measurement noise.
Eigen::Matrix3d IsotropicCovariance(double sigma) {
  return Eigen::Matrix3d::Identity() * sigma * sigma;
}

class FrameLoop {
 public:
  FrameLoop(const InferOptions& options, const fs::path& sequence_path, const fs::path& out,
            const fs::path& intrinsics)
      : o_(options), out_(out), seq_(io::Sequence::Open(sequence_path, intrinsics)) {}

  InferSummary Run();

 private:
  void ProcessFrame(size_t k, const cv::Mat& bgr, const Pose3& prev_from_cur_net);
  // Keyframes, graph and map for frame k whose pose world_from_cam_[k] is set.
  void PostPose(size_t k, const cv::Mat& bgr, const cv::Mat& depth, const Pose3& M,
                const Eigen::Matrix3d& t_cov, double rotation_sigma);
  void FlushPending(double ratio);
  void Keyframe(size_t k, const cv::Mat& bgr, const cv::Mat& depth);
  void Optimize(const char* why);
  void Integrate(size_t k, const cv::Mat& bgr, const cv::Mat& depth);

  const InferOptions& o_;
  fs::path out_;
  io::Sequence seq_;
  StageTimer timer_;
  InferSummary summary_;
  bool pose_only_ = false;
  std::string fusion_;
  bool use_graph_ = false, use_keyframes_ = false;

  std::unique_ptr<PoseSource> pose_source_;
  std::unique_ptr<depth::DepthBackend> depth_;
  std::optional<ScaleEstimator> estimator_;
  std::optional<ScaleFilter> filter_;
  std::optional<KeyframeSelector> selector_;
  std::optional<LoopDetector> loops_;
  PoseGraph graph_;
  std::optional<TsdfVolume> tsdf_;

  // Per frame.
  std::vector<Pose3> world_from_cam_;
  std::vector<int> anchor_;           // keyframe id each frame hangs from
  std::vector<Pose3> kf_from_frame_;  // its pose in that keyframe
  std::vector<size_t> keyframe_frames_;  // keyframe id -> frame
  EdgeCovarianceAccumulator edge_acc_;
  int keyframes_since_opt_ = 0;
  bool loop_since_opt_ = false;
  std::vector<IntegratedFrame> integrated_;
  std::vector<StepRecord> steps_;  // output.write_steps
  double step_rotation_sigma_ = 0;  // the step's rotation std (radians), for the graph edges
  Pose3 last_feature_step_ = Pose3::Identity();  // pose.source feature: constant-velocity fallback
  int feature_fallbacks_ = 0;

  // Previous frame.
  PreparedFrame prev_prepared_;
  cv::Mat prev_depth_;
  double last_measured_scale_ = 1.0;
  bool have_measured_scale_ = false;
  // Frames composed before the scale was initialised (see ProcessFrame).
  struct PendingFrame {
    size_t frame;
    cv::Mat bgr, depth;
    Pose3 M;
    Eigen::Matrix3d t_cov;
    double rotation_sigma;
  };
  std::vector<PendingFrame> pending_;
  size_t processed_ = 0;  // the frame being processed (poses 0..processed_ exist)
};

InferSummary FrameLoop::Run() {
  Stopwatch total;
  const size_t n = seq_.size();
  if (n == 0) throw Error(Str(seq_.path().string(), ": the sequence has no frames"));
  const std::string device = o_.runtime.device;
  depth_ = depth::MakeDepthBackend(o_.depth, seq_, device);  // config errors before loading nets
  pose_source_ = MakePoseSource(o_.pose, seq_, device);
  pose_only_ = !depth_->gives_depth();
  fusion_ = pose_only_ ? "network" : o_.pose.source == "feature" ? "feature" : o_.fusion;
  log::Info("infer: ", seq_.path().string(), " (", n, " frames, ", seq_.intrinsics().width, "x",
            seq_.intrinsics().height, ") -> ", out_.string());
  log::Info("pose: ", pose_source_->Describe());
  log::Info("depth: ", depth_->name());
  if (pose_only_) {
    log::Info("pose-only mode (depth.backend: none): the trajectory is the pose source's, with its "
              "translations UNSCALED (network units); no scale estimation, filter, pose graph "
              "or map");
  } else {
    log::Info("translation: ",
              fusion_ == "ukf"       ? Str("scale UKF (model ", o_.ukf.model, ")")
              : fusion_ == "feature" ? std::string("the feature odometry's (no network)")
                                     : fusion_,
              "; rotation: ",
              fusion_ == "feature" ? "the feature odometry's"
              : o_.ukf.rotation == "fused"
                  ? Str("fused (network ", o_.ukf.rotation_sigma_deg, " deg, measurement ",
                        o_.ukf.measurement_rotation_sigma_deg, " deg per axis)")
                  : "the network's",
              "; scale measurements: ", o_.scale.method);
    estimator_.emplace(o_.scale, seq_.intrinsics());
    last_measured_scale_ = o_.ukf.initial_scale;
    if (fusion_ == "ukf") filter_.emplace(o_.ukf);
    use_graph_ = o_.graph.enabled;
    if (use_graph_ && o_.graph.loops.enabled) loops_.emplace(o_.graph.loops, seq_.intrinsics());
  }
  if (o_.map.enabled) tsdf_.emplace(o_.map.tsdf);
  use_keyframes_ = use_graph_ || (tsdf_ && o_.map.integrate == "keyframes");
  if (use_keyframes_) selector_.emplace(o_.keyframes);
  if (o_.output.write_depth && !pose_only_) {
    EnsureDirectory(out_ / "depth");
    io::Intrinsics intr = seq_.intrinsics();
    intr.depth_unit_m = o_.output.depth_unit_m;
    intr.num_frames = static_cast<int>(n);
    io::WriteIntrinsics(out_ / "intrinsics.yaml", intr);
  }

  world_from_cam_.assign(n, Pose3::Identity());
  if (o_.output.write_steps) steps_.assign(n, StepRecord{});
  anchor_.assign(n, 0);
  kf_from_frame_.assign(n, Pose3::Identity());
  ProgressBar bar("infer", static_cast<int64_t>(n));

  // Frame 0.
  cv::Mat prev_bgr;
  try {
    {
      StageTimer::Scoped t(timer_, "io");
      prev_bgr = seq_.Rgb(0);
    }
    ProcessFrame(0, prev_bgr, Pose3::Identity());
  } catch (...) {
    RethrowForFrame(seq_, 0);
  }
  bar.Update(1);

  const size_t batch = static_cast<size_t>(o_.pose.batch);
  for (size_t start = 1; start < n; start += batch) {
    const size_t end = std::min(n, start + batch);
    std::vector<size_t> index;
    std::vector<cv::Mat> prev, cur;
    for (size_t k = start; k < end; ++k) {
      try {
        StageTimer::Scoped t(timer_, "io");
        cv::Mat bgr = seq_.Rgb(k);
        index.push_back(k);
        prev.push_back(cur.empty() ? prev_bgr : cur.back());
        cur.push_back(bgr);
      } catch (...) {
        RethrowForFrame(seq_, k);
      }
    }
    std::vector<Pose3> rel;
    try {
      StageTimer::Scoped t(timer_, "pose");
      rel = pose_source_->Estimate(index, prev, cur);
    } catch (...) {
      RethrowForFrame(seq_, start);
    }
    if (rel.size() != index.size())
      throw Error(Str("pose source returned ", rel.size(), " poses for ", index.size(), " pairs"));
    for (size_t i = 0; i < index.size(); ++i) {
      try {
        ProcessFrame(index[i], cur[i], rel[i]);
      } catch (...) {
        RethrowForFrame(seq_, index[i]);
      }
      const double fps = static_cast<double>(index[i] + 1) / std::max(1e-9, total.Seconds());
      bar.Update(static_cast<int64_t>(index[i] + 1), Str(std::lround(fps * 10) / 10.0, " fps"));
    }
    prev_bgr = cur.back();
  }
  bar.Finish();
  if (!pending_.empty()) {
    log::Warn("no frame gave a scale measurement: the trajectory's translations are the pose "
              "source's times ukf.initial_scale (", o_.ukf.initial_scale, ")");
    FlushPending(1.0);
  }

  // Final optimisation of what the periodic ones left over.
  if (use_graph_ && (keyframes_since_opt_ > 0 || loop_since_opt_)) Optimize("end of sequence");

  // Trajectory.
  summary_.frames = static_cast<int>(n);
  summary_.trajectory.resize(n);
  for (size_t i = 0; i < n; ++i) {
    summary_.trajectory[i].timestamp = seq_.Timestamp(i);
    summary_.trajectory[i].world_from_cam = world_from_cam_[i];
  }
  {
    StageTimer::Scoped t(timer_, "io");
    io::WriteTumTrajectory(out_ / "trajectory.txt", summary_.trajectory);
    if (o_.output.write_steps) WriteSteps(out_ / "steps.csv", steps_);
  }
  if (feature_fallbacks_ > 0)
    log::Info("feature odometry: ", feature_fallbacks_,
              " frame pair(s) without a measurement repeated the previous step");

  // Map outputs.
  if (tsdf_) {
    io::Mesh mesh, cloud;
    {
      StageTimer::Scoped t(timer_, "mesh");
      mesh = tsdf_->ExtractMesh();
      if (o_.output.write_cloud) cloud = tsdf_->ExtractPointCloud();
    }
    summary_.mesh_vertices = mesh.vertices.size();
    summary_.mesh_triangles = mesh.triangles.size();
    StageTimer::Scoped t(timer_, "io");
    io::WritePly(out_ / "mesh.ply", mesh);
    if (o_.output.write_cloud) io::WritePly(out_ / "cloud.ply", cloud);
    if (o_.map.preview_width > 0) {
      PreviewOptions preview;
      preview.width = o_.map.preview_width;
      io::WriteImage(out_ / "preview.png", RenderPreview(mesh, preview));
    }
    if (mesh.triangles.empty()) log::Warn("the map is empty: mesh.ply has no triangles");
    log::Info("map: ", tsdf_->num_blocks(), " blocks, mesh ", mesh.vertices.size(), " vertices, ",
              mesh.triangles.size(), " triangles");
  }

  summary_.seconds = total.Seconds();
  summary_.fps = summary_.frames / std::max(1e-9, summary_.seconds);
  summary_.keyframes = static_cast<int>(keyframe_frames_.size());

  // timing.json
  nlohmann::ordered_json timing;
  timing["frames"] = summary_.frames;
  timing["total_s"] = summary_.seconds;
  timing["fps"] = summary_.fps;
  nlohmann::ordered_json stages = nlohmann::ordered_json::object();
  for (const char* stage : kInferStages) {
    const double s = timer_.TotalSeconds(stage);
    stages[stage] = {{"ms_per_frame", 1000.0 * s / summary_.frames}, {"total_s", s}};
  }
  timing["stages"] = stages;
  WriteFileAtomic(out_ / "timing.json", timing.dump(2) + "\n");

  std::string per_stage;
  for (const char* stage : kInferStages)
    per_stage += Str(" ", stage, " ", std::lround(10000.0 * timer_.TotalSeconds(stage) /
                                                  summary_.frames) / 10.0, " ms");
  log::Info("done: ", summary_.frames, " frames in ", summary_.seconds, " s (", summary_.fps,
            " fps); per frame:", per_stage);
  log::Info("scale measurements on ", summary_.measurements, " of ", std::max(0, summary_.frames - 1),
            " frame pairs; ", summary_.keyframes, " keyframes, ", summary_.loop_edges,
            " loop edges, ", summary_.optimizations, " optimisations, ", summary_.reintegrations,
            " re-integrations");
  return summary_;
}

void FrameLoop::ProcessFrame(size_t k, const cv::Mat& bgr, const Pose3& prev_from_cur_net) {
  // Depth.
  cv::Mat depth;
  if (!pose_only_) {
    {
      StageTimer::Scoped t(timer_, "depth");
      depth = depth_->Depth(k, bgr);
    }
    if (depth.empty() || depth.size() != bgr.size() || depth.type() != CV_32FC1)
      throw Error(Str("the depth backend returned no CV_32F depth map of the frame's size"));
    if (o_.output.write_depth) {
      StageTimer::Scoped t(timer_, "io");
      io::WriteDepthPng(out_ / "depth" / (FrameStem(k) + ".png"), depth, o_.output.depth_unit_m);
    }
  }

  // Scale measurement and translation.
  Eigen::Matrix3d t_cov = Eigen::Matrix3d::Zero();
  Pose3 M = Pose3::Identity();
  if (k > 0) {
    const Eigen::Vector3d u = prev_from_cur_net.translation();
    std::optional<Measurement> z;
    std::optional<Pose3> measured;  // the measurement's full prev_from_cur
    if (estimator_) {
      StageTimer::Scoped t(timer_, "scale");
      PreparedFrame cur = estimator_->Prepare(bgr, depth);
      const ScaleResult r = estimator_->Estimate(prev_prepared_, cur);
      if (r.measurement) {
        Measurement m;
        m.t_metric_prev_from_cur = r.measurement->prev_from_cur.translation();
        m.inliers = r.quality.inliers;
        m.inlier_ratio = r.quality.inlier_ratio;
        m.rmse_px = r.quality.rmse_px;
        z = m;
        measured = r.measurement->prev_from_cur;
        ++summary_.measurements;
      } else {
        log::Debug(seq_.FrameName(k), ": no scale measurement: ", r.reason);
      }
      prev_prepared_ = std::move(cur);
    }
    Eigen::Vector3d t_k = u;
    Eigen::Matrix3d R_k = prev_from_cur_net.linear();
    double scale_after = 0;
    bool updated = false;
    {
      StageTimer::Scoped t(timer_, "ukf");
      const double sig_rel = o_.ukf.translation_sigma_rel, sig_abs = o_.ukf.translation_sigma_abs;
      // (F9): the rotation, fused with the measured one or the network's as it is.
      const Eigen::Matrix3d R_meas =
          measured ? Eigen::Matrix3d(measured->linear()) : Eigen::Matrix3d::Identity();
      const RotationFusionResult rot =
          FuseRotation(o_.ukf, R_k, measured ? &R_meas : nullptr, z ? z->inliers : 0,
                       z ? z->rmse_px : 0.0);
      // The graph edge's rotation std: the fused rotation's own, or graph's
      // odometry_rotation_sigma_deg for the network's rotation as it is.
      step_rotation_sigma_ = fusion_ == "ukf" && o_.ukf.rotation == "fused"
                                 ? rot.sigma_rad
                                 : o_.graph.pose_graph.odometry_rotation_sigma_deg * kDegToRad;
      if (fusion_ == "feature") {
        // The feature odometry alone: its full metric pose, or constant velocity without one.
        if (measured) {
          last_feature_step_ = *measured;
        } else {
          ++feature_fallbacks_;
        }
        t_k = last_feature_step_.translation();
        R_k = last_feature_step_.linear();
        const double sigma_r =
            o_.ukf.measurement_rotation_sigma_deg * kDegToRad *
            std::sqrt(QualityFactor(o_.ukf, z ? z->inliers : 0, z ? z->rmse_px : 0.0));
        step_rotation_sigma_ = measured ? sigma_r : o_.ukf.rotation_sigma_deg * kDegToRad;
        t_cov = measured ? Updater(o_.ukf).MeasurementNoise(*z)
                         : IsotropicCovariance(sig_rel * t_k.norm() + sig_abs);
      } else if (fusion_ == "ukf") {
        R_k = rot.R;
        const ScaleFilterResult r = filter_->Step(u, z);
        t_k = r.t_corrected;
        t_cov = r.covariance;
        scale_after = r.scale;
        updated = r.updated;
      } else if (fusion_ == "measurement") {
        if (z) {
          t_k = z->t_metric_prev_from_cur;
          if (u.norm() > o_.ukf.min_translation_norm) {
            last_measured_scale_ = t_k.norm() / u.norm();
            have_measured_scale_ = true;
          }
          t_cov = IsotropicCovariance(o_.ukf.measurement_sigma);
        } else {
          t_k = last_measured_scale_ * u;
          t_cov = IsotropicCovariance(sig_rel * t_k.norm() + sig_abs);
        }
      } else {
        t_cov = IsotropicCovariance(sig_rel * t_k.norm() + sig_abs);
      }
    }
    log::Debug(seq_.FrameName(k), ": u ", u.transpose(), " | z ",
               z ? Str(z->t_metric_prev_from_cur.transpose(), " (", z->inliers, " inliers)")
                 : std::string("none"),
               " | t ", t_k.transpose());
    M = geometry::MakePose(R_k, t_k);
    if (!steps_.empty()) {
      StepRecord& rec = steps_[k];
      rec.source = prev_from_cur_net;
      rec.measured = measured;
      rec.inliers = z ? z->inliers : 0;
      rec.rmse_px = z ? z->rmse_px : 0.0;
      rec.scale = scale_after;
      rec.updated = updated;
    }
  } else if (estimator_) {
    StageTimer::Scoped t(timer_, "scale");
    prev_prepared_ = estimator_->Prepare(bgr, depth);
  }

  // Scale initialisation: until the first measurement has set the scale, frames are composed
  // with ukf.initial_scale and held back; then their translations are rescaled (exact: every
  // position scales with them) and they go through keyframes, graph and map in order.
  const bool ready = fusion_ == "network" || fusion_ == "feature" ||
                     (fusion_ == "ukf" && filter_->state().scale_initialized) ||
                     (fusion_ == "measurement" && have_measured_scale_);
  if (!ready) {
    if (k > 0) world_from_cam_[k] = geometry::Orthonormalize(world_from_cam_[k - 1] * M);
    pending_.push_back({k, bgr, depth, M, t_cov, step_rotation_sigma_});
    return;
  }
  if (!pending_.empty()) {
    const double scale = fusion_ == "ukf" ? filter_->state().scale : last_measured_scale_;
    FlushPending(scale / o_.ukf.initial_scale);
  }
  if (k > 0) world_from_cam_[k] = geometry::Orthonormalize(world_from_cam_[k - 1] * M);
  PostPose(k, bgr, depth, M, t_cov, step_rotation_sigma_);
}

void FrameLoop::FlushPending(double ratio) {
  if (pending_.empty()) return;
  log::Info("scale: the first ", pending_.size(),
            " frame(s), composed before the first scale measurement, rescaled by ", ratio);
  for (PendingFrame& p : pending_) {
    p.M.translation() *= ratio;
    p.t_cov *= ratio * ratio;
    if (p.frame > 0)
      world_from_cam_[p.frame] = geometry::Orthonormalize(world_from_cam_[p.frame - 1] * p.M);
    PostPose(p.frame, p.bgr, p.depth, p.M, p.t_cov, p.rotation_sigma);
  }
  pending_.clear();
}

void FrameLoop::PostPose(size_t k, const cv::Mat& bgr, const cv::Mat& depth, const Pose3& M,
                         const Eigen::Matrix3d& t_cov, double rotation_sigma) {
  processed_ = k;
  if (!steps_.empty()) steps_[k].used = M;
  if (k > 0 && use_keyframes_) edge_acc_.Add(M, StepCovariance(t_cov, rotation_sigma));

  // Keyframes, pose graph, anchors.
  bool is_keyframe = false;
  if (use_keyframes_) {
    is_keyframe = selector_->Consider(static_cast<int>(k), world_from_cam_[k]);
    if (is_keyframe) {
      Keyframe(k, bgr, depth);  // sets the anchor of k (itself) before any optimisation
    } else {
      anchor_[k] = static_cast<int>(keyframe_frames_.size()) - 1;
      kf_from_frame_[k] = geometry::InversePose(world_from_cam_[keyframe_frames_.back()]) *
                          world_from_cam_[k];
    }
  }

  // Map.
  if (tsdf_ && (o_.map.integrate == "all" || is_keyframe)) Integrate(k, bgr, depth);
}

void FrameLoop::Keyframe(size_t k, const cv::Mat& bgr, const cv::Mat& depth) {
  const int id = static_cast<int>(keyframe_frames_.size());
  keyframe_frames_.push_back(k);
  anchor_[k] = id;
  kf_from_frame_[k] = Pose3::Identity();
  if (!use_graph_) return;
  StageTimer::Scoped t(timer_, "posegraph");
  graph_.AddPose(id, world_from_cam_[k]);
  if (id > 0) {
    PoseGraphEdge edge;
    edge.from = id - 1;
    edge.to = id;
    edge.from_from_to = geometry::Orthonormalize(edge_acc_.kf_from_cur());
    const auto& g = o_.graph.pose_graph;
    edge.information = InformationFromCovariance(edge_acc_.covariance(), g.min_translation_sigma,
                                                 g.min_rotation_sigma_deg * kDegToRad);
    edge.kind = EdgeKind::kOdometry;
    graph_.AddEdge(edge);
  }
  edge_acc_.Reset();
  if (loops_) {
    const std::vector<LoopClosure> found = loops_->AddKeyframe(id, bgr, depth, world_from_cam_[k]);
    for (const LoopClosure& loop : found) {
      PoseGraphEdge edge;
      edge.from = loop.old_id;
      edge.to = loop.new_id;
      edge.from_from_to = loop.old_from_new;
      edge.information = loop.information;
      edge.kind = EdgeKind::kLoop;
      graph_.AddEdge(edge);
      ++summary_.loop_edges;
      loop_since_opt_ = true;
      log::Info(seq_.FrameName(k), ": loop closure keyframe ", loop.new_id, " (frame ", k,
                ") -> keyframe ", loop.old_id, " (frame ", keyframe_frames_[loop.old_id], "), ",
                loop.quality.inliers, " inliers");
    }
  }
  ++keyframes_since_opt_;
  if (loop_since_opt_) {
    Optimize("loop closure");
  } else if (keyframes_since_opt_ >= o_.graph.pose_graph.optimize_every) {
    Optimize("periodic");
  }
}

void FrameLoop::Optimize(const char* why) {
  PoseGraphSummary s;
  {
    StageTimer::Scoped t(timer_, "posegraph");
    s = graph_.Optimize(o_.graph.pose_graph);
  }
  keyframes_since_opt_ = 0;
  loop_since_opt_ = false;
  ++summary_.optimizations;
  if (!s.usable) {
    log::Warn("pose graph (", why, "): Ceres found no usable solution; poses kept. ", s.Report());
    return;
  }
  log::Debug("pose graph (", why, "): ", s.Report());
  if (s.loop_edges_rejected > 0)
    log::Info("pose graph: ", s.loop_edges_rejected, " loop edge(s) rejected by the gate");
  const std::map<int, Pose3> poses = graph_.Poses();
  std::vector<Pose3> kf_pose(keyframe_frames_.size());
  for (size_t id = 0; id < keyframe_frames_.size(); ++id) {
    const auto it = poses.find(static_cast<int>(id));
    kf_pose[id] = it != poses.end() ? it->second : world_from_cam_[keyframe_frames_[id]];
  }
  {
    StageTimer::Scoped t(timer_, "posegraph");
    // Every processed frame follows its keyframe (the current frame included: it is a keyframe
    // or hangs from the last one, so the next step composes onto the corrected pose).
    for (size_t j = 0; j <= processed_; ++j)
      world_from_cam_[j] = geometry::Orthonormalize(kf_pose[anchor_[j]] * kf_from_frame_[j]);
    selector_->UpdateLastKeyframePose(kf_pose.back());
    if (loops_) loops_->UpdatePoses(poses);
  }
  if (!tsdf_) return;
  StageTimer::Scoped t(timer_, "tsdf");
  const double max_t = o_.map.reintegrate_translation;
  const double max_r = o_.map.reintegrate_rotation_deg * kDegToRad;
  for (IntegratedFrame& f : integrated_) {
    const Pose3& now = world_from_cam_[f.frame];
    if (geometry::TranslationDistance(now, f.world_from_cam) <= max_t &&
        geometry::RotationDistance(now, f.world_from_cam) <= max_r)
      continue;
    tsdf_->Reintegrate(f.depth, f.bgr, seq_.intrinsics(), f.world_from_cam, now);
    f.world_from_cam = now;
    ++summary_.reintegrations;
  }
}

void FrameLoop::Integrate(size_t k, const cv::Mat& bgr, const cv::Mat& depth) {
  StageTimer::Scoped t(timer_, "tsdf");
  const cv::Mat color = o_.map.tsdf.integrate_color ? bgr : cv::Mat();
  tsdf_->Integrate(depth, color, seq_.intrinsics(), world_from_cam_[k]);
  if (use_graph_) integrated_.push_back({k, depth, color, world_from_cam_[k]});
}

}  // namespace

InferSummary RunInfer(const InferOptions& options, const fs::path& sequence, const fs::path& out,
                      const fs::path& intrinsics) {
  options.Check();
  EnsureDirectory(out);
  LogFileGuard log_file(out / "log.txt");
  models::ApplyTorchRuntime(options.runtime);
  WriteResolvedConfig(out, options);
  FrameLoop loop(options, sequence, out, intrinsics);
  return loop.Run();
}

}  // namespace bodyslam::slam
