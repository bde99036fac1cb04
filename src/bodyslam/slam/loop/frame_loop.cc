#include "bodyslam/slam/loop/frame_loop.h"

#include <cmath>
#include <cstdio>
#include <deque>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <optional>
#include <vector>

#include "bodyslam/core/config.h"
#include "bodyslam/core/error.h"
#include "bodyslam/core/file_util.h"
#include "bodyslam/core/log.h"
#include "bodyslam/core/source_commit.h"
#include "bodyslam/core/timer.h"
#include "bodyslam/depth/depth_backend.h"
#include "bodyslam/eval/run_report.h"
#include "bodyslam/geometry/pose.h"
#include "bodyslam/geometry/rotation.h"
#include "bodyslam/io/image_io.h"
#include "bodyslam/io/ply.h"
#include "bodyslam/io/sequence.h"
#include "bodyslam/models/runtime/torch_runtime.h"
#include "bodyslam/slam/filter/rotation_fusion.h"
#include "bodyslam/slam/filter/scale_filter.h"
#include "bodyslam/slam/graph/edge_covariance.h"
#include "bodyslam/slam/graph/keyframes.h"
#include "bodyslam/slam/graph/loop_detector.h"
#include "bodyslam/slam/graph/pose_graph.h"
#include "bodyslam/slam/loop/depth_writer.h"
#include "bodyslam/slam/loop/pose_source.h"
#include "bodyslam/slam/loop/scene_lengths.h"
#include "bodyslam/slam/loop/translation_fusion.h"
#include "bodyslam/slam/map/preview.h"
#include "bodyslam/slam/map/tsdf_volume.h"
#include "bodyslam/slam/odometry/scale_estimator.h"

namespace bodyslam::slam {
namespace fs = std::filesystem;
using geometry::Pose3;

namespace {

using geometry::kDegToRad;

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

// A frame fused into the TSDF, kept for re-integration after pose-graph updates: depth in
// 16-bit units of `quantum` metres (it was fused with exactly that depth), colour or empty.
struct IntegratedFrame {
  size_t frame = 0;
  cv::Mat depth16, bgr;
  Pose3 world_from_cam = Pose3::Identity();  // the pose it was integrated with
  size_t Bytes() const {
    return depth16.total() * depth16.elemSize() + bgr.total() * bgr.elemSize();
  }
};

// Depth quantised to 16 bits of `quantum` metres; invalid (0, NaN, beyond 65535 units) -> 0.
cv::Mat QuantizeDepth(const cv::Mat& depth, double quantum) {
  cv::Mat q(depth.size(), CV_16UC1);
  for (int y = 0; y < depth.rows; ++y) {
    const float* d = depth.ptr<float>(y);
    uint16_t* o = q.ptr<uint16_t>(y);
    for (int x = 0; x < depth.cols; ++x) {
      const double v = std::isfinite(d[x]) && d[x] > 0 ? std::round(d[x] / quantum) : 0.0;
      o[x] = v > 0 && v <= 65535.0 ? static_cast<uint16_t>(v) : 0;
    }
  }
  return q;
}

cv::Mat DequantizeDepth(const cv::Mat& depth16, double quantum) {
  cv::Mat d;
  depth16.convertTo(d, CV_32FC1, quantum);
  return d;
}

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

void WriteSteps(const fs::path& file, const std::vector<StepRecord>& steps,
                const std::vector<char>& written) {
  std::string csv =
      "frame,u_x,u_y,u_z,rnet_x,rnet_y,rnet_z,measured,z_x,z_y,z_z,rmeas_x,rmeas_y,rmeas_z,"
      "inliers,rmse_px,t_x,t_y,t_z,r_x,r_y,r_z,scale,updated\n";
  const auto vec = [](const Eigen::Vector3d& v) {
    char buf[96];
    std::snprintf(buf, sizeof(buf), "%.9g,%.9g,%.9g", v.x(), v.y(), v.z());
    return std::string(buf);
  };
  for (size_t k = 1; k < steps.size(); ++k) {
    if (!written[k]) continue;  // the first good frame, or a skipped one
    const StepRecord& r = steps[k];
    const Pose3 m = r.measured.value_or(Pose3::Identity());
    csv +=
        Str(k, ",", vec(r.source.translation()), ",", vec(geometry::LogSO3(r.source.linear())), ",",
            r.measured ? 1 : 0, ",", vec(m.translation()), ",", vec(geometry::LogSO3(m.linear())),
            ",", r.inliers, ",", r.rmse_px, ",", vec(r.used.translation()), ",",
            vec(geometry::LogSO3(r.used.linear())), ",", r.scale, ",", r.updated ? 1 : 0, "\n");
  }
  WriteFileAtomic(file, csv);
}

class FrameLoop {
 public:
  FrameLoop(const InferOptions& options, const fs::path& sequence_path, const fs::path& out,
            const fs::path& intrinsics)
      : o_(options), out_(out), seq_(io::Sequence::Open(sequence_path, intrinsics)) {}

  // Start, the first frame, batches of frames, the end: the named steps below.
  InferSummary Run();

 private:
  // The next pose.batch good frames, each paired with the good frame before it.
  struct FrameBatch {
    std::vector<size_t> prev_index, index;
    std::vector<cv::Mat> prev, cur;
  };
  // Depth and pose backends, the fusion mode, the log's description of the run, per-frame state.
  void Start();
  // The first good frame (the world frame): its depth, the scene's lengths, then the stages.
  void StartFromFirstFrame();
  // False when no good frame is left.
  bool ReadNextBatch(FrameBatch& batch, ProgressBar& bar);
  // Poses of the batch's pairs in one call of the pose source, then each frame (ProcessFrame).
  void ProcessBatch(const FrameBatch& batch, ProgressBar& bar, const Stopwatch& total);
  // Frames still waiting for the scale, and the last pose-graph optimisation.
  void FinishScaleAndGraph();
  void WriteTrajectory();  // trajectory.txt, steps.csv, skipped_frames.txt
  void WriteMap();         // mesh.ply, preview.png, cloud.ply
  void WriteTiming();      // timing.json
  void WriteReport();      // report.html
  void LogDone() const;
  // Frame k's image into `bgr`; false when it cannot be read and input.on_bad_frame is skip
  // (warned and recorded); otherwise read errors propagate naming the frame.
  bool ReadFrame(size_t k, cv::Mat& bgr);
  // Frame k, paired with the previous good frame prev_of_[k] (k itself for the first frame).
  void ProcessFrame(size_t k, const cv::Mat& bgr, const Pose3& prev_from_cur_net);
  // Keyframes, graph and map for frame k whose pose world_from_cam_[k] is set.
  void PostPose(size_t k, const cv::Mat& bgr, const cv::Mat& depth, const Pose3& M,
                const Eigen::Matrix3d& t_cov, double rotation_sigma);
  void FlushPending(double ratio);
  // Whether the poses are metric: the scale came from a measurement (or needs none).
  bool ScaleKnown() const;
  void Keyframe(size_t k, const cv::Mat& bgr, const cv::Mat& depth);
  // A pose-graph optimisation (`scope`: the sliding window, or the whole graph), then the poses of
  // the frames that hang from the keyframes it could move.
  void Optimize(const char* why, OptimizeScope scope);
  void Integrate(size_t k, const cv::Mat& bgr, const cv::Mat& depth);
  // scale.every: whether frame pair number `pair` (1 = the pair that ends at the second good
  // frame) is measured, and whether the depth of the frame that ends pair `pair` is needed when
  // that frame is processed (the next pair is measured, or map.integrate: all).
  bool PairMeasured(size_t pair) const;
  bool NeedsDepthNow(size_t pair) const;
  // Frame k's depth: computed (or taken from first_depth_ / batch_depth_), checked, counted and
  // queued for OUT/depth/.
  cv::Mat DepthOf(size_t k, const cv::Mat& bgr);
  // With depth.zoe.batch_size > 1: the depth of the frames of a pose batch that will need it now,
  // in batches of that size, into batch_depth_.
  void DepthForBatch(const std::vector<size_t>& frames, const std::vector<cv::Mat>& bgrs);
  // scene_lengths: first_depth: the scene's lengths (scene_lengths.h) from the first frame's depth.
  void TakeSceneLengths(const cv::Mat& depth);
  // The scale estimator, filter, loop detector, keyframe selector, TSDF and depth writer, built
  // from o_ once the lengths are known.
  void BuildStages();

  // The options as given, with scene_lengths: first_depth the lengths taken from the scene.
  InferOptions o_;
  fs::path out_;
  io::Sequence seq_;
  StageTimer timer_;
  InferSummary summary_;
  bool pose_only_ = false;
  FusionMode fusion_mode_ = FusionMode::kUkf;
  std::unique_ptr<TranslationFusion> fusion_;  // forms each step's translation (step 4)
  bool use_graph_ = false, use_keyframes_ = false;

  std::unique_ptr<PoseSource> pose_source_;
  std::unique_ptr<DepthWriter> depth_writer_;  // output.write_depth, on its own thread
  std::unique_ptr<depth::DepthBackend> depth_;
  std::optional<ScaleEstimator> estimator_;
  std::optional<RotationFusion> rotation_;  // the step's rotation (ukf.rotation, ukf.noise)
  std::optional<KeyframeSelector> selector_;
  std::optional<LoopDetector> loops_;
  PoseGraph graph_;
  std::optional<TsdfVolume> tsdf_;

  // Per frame.
  std::vector<Pose3> world_from_cam_;
  std::vector<int> anchor_;              // keyframe id each frame hangs from
  std::vector<Pose3> kf_from_frame_;     // its pose in that keyframe
  std::vector<size_t> keyframe_frames_;  // keyframe id -> frame
  EdgeCovarianceAccumulator edge_acc_;
  int keyframes_since_opt_ = 0;
  bool loop_since_opt_ = false;
  std::deque<IntegratedFrame> integrated_;  // the last map.reintegrate_keep fused frames
  size_t integrated_bytes_ = 0;
  double depth_quantum_ = 1e-5;     // metres per unit of IntegratedFrame::depth16
  bool map_full_ = false;           // map.max_memory_mb reached
  std::vector<StepRecord> steps_;   // output.write_steps
  double step_rotation_sigma_ = 0;  // the step's rotation std (radians), for the graph edges

  // Previous frame.
  PreparedFrame prev_prepared_;
  cv::Mat prev_depth_;
  cv::Mat first_depth_;  // the first good frame's depth, computed before BuildStages
  std::map<size_t, cv::Mat> batch_depth_;  // depth computed ahead with its pose batch
  size_t pairs_done_ = 0;                  // frame pairs processed (the current one included)
  cv::Mat prev_bgr_;                       // the last good frame read
  size_t prev_good_ = 0;                   // its index
  size_t next_ = 0;                        // the next frame to read
  static constexpr size_t kStateLogEvery = 1000;  // frames between the log's state lines
  // Frames composed before the scale was initialised (see ProcessFrame).
  struct PendingFrame {
    size_t frame;
    cv::Mat bgr, depth;
    Pose3 M;
    Eigen::Matrix3d t_cov;
    double rotation_sigma;
  };
  std::vector<PendingFrame> pending_;
  bool scale_wait_over_ = false;  // scale_wait_frames passed without a measurement
  size_t processed_ = 0;          // the frame being processed (poses 0..processed_ exist)
  size_t first_ = 0;              // the first good frame: the world frame, pose identity
  std::vector<size_t> prev_of_;   // per frame: the good frame it is paired with
  std::vector<char> good_;        // per frame: read and processed (not skipped)

  void LogState(size_t k) const;
  void UpdateMemorySummary();
};

bool FrameLoop::ReadFrame(size_t k, cv::Mat& bgr) {
  try {
    StageTimer::Scoped t(timer_, "io");
    bgr = seq_.Rgb(k);
    return true;
  } catch (const UsageError&) {
    throw;
  } catch (const std::exception& e) {
    const std::string name = seq_.FrameName(k);
    std::string what = e.what();
    if (what.find(name) == std::string::npos) what = Str(name, ": ", what);
    if (o_.input.on_bad_frame != BadFrames::kSkip)
      throw Error(Str(what, " (input.on_bad_frame: skip would leave the frame out)"));
    log::Warn(what, "; frame skipped (input.on_bad_frame: skip)");
    summary_.skipped.push_back(k);
    summary_.skipped_names.push_back(name);
    return false;
  }
}

void FrameLoop::UpdateMemorySummary() {
  if (tsdf_) {
    summary_.tsdf_blocks = tsdf_->num_blocks();
    summary_.tsdf_mb = static_cast<double>(tsdf_->memory_bytes()) / (1024.0 * 1024.0);
  }
  summary_.stored_frames = integrated_.size();
  summary_.peak_stored_frames = std::max(summary_.peak_stored_frames, integrated_.size());
  summary_.stored_mb = static_cast<double>(integrated_bytes_) / (1024.0 * 1024.0);
  summary_.peak_pending_frames = std::max(summary_.peak_pending_frames, pending_.size());
  summary_.loop_candidates = loops_ ? loops_->size() : 0;
}

void FrameLoop::LogState(size_t k) const {
  log::Info(seq_.FrameName(k), ": ", keyframe_frames_.size(), " keyframes, ", summary_.loop_edges,
            " loop edges, ", summary_.loop_candidates, " loop candidates; map ",
            summary_.tsdf_blocks, " blocks (", std::lround(summary_.tsdf_mb * 10) / 10.0, " MB); ",
            summary_.stored_frames, " frames kept for re-integration (",
            std::lround(summary_.stored_mb * 10) / 10.0, " MB); ", pending_.size(),
            " frames waiting for the scale");
}

void FrameLoop::TakeSceneLengths(const cv::Mat& depth) {
  const std::optional<SceneDepth> scene = depth.empty() ? std::nullopt : MeasureSceneDepth(depth);
  if (!scene) {
    log::Warn(seq_.FrameName(first_),
              ": fewer than 1 % of its depth pixels are valid, so the scene's lengths cannot be "
              "taken from it (scene_lengths: first_depth): the configured metres are kept");
    return;
  }
  log::Info("scene lengths from ", seq_.FrameName(first_),
            "'s depth (scene_lengths: first_depth): median ", scene->median_m,
            " m, 99th percentile ", scene->p99_m, " m (",
            std::lround(scene->valid_fraction * 1000) / 10.0, " % valid)");
  for (const std::string& line : ApplySceneLengths(*scene, o_)) log::Info("  ", line);
  o_.Check();
  summary_.scene_depth_median_m = scene->median_m;
  summary_.scene_depth_p99_m = scene->p99_m;
  WriteResolvedConfig(out_, o_);  // config.yaml: the lengths the run used
}

void FrameLoop::BuildStages() {
  fusion_ = MakeTranslationFusion(fusion_mode_, o_);
  if (!pose_only_) {
    estimator_.emplace(o_.scale, seq_.intrinsics());
    use_graph_ = o_.graph.enabled;
    if (use_graph_ && o_.graph.loops.enabled) loops_.emplace(o_.graph.loops, seq_.intrinsics());
  }
  if (o_.map.enabled) tsdf_.emplace(o_.map.tsdf);
  use_keyframes_ = use_graph_ || (tsdf_ && o_.map.integrate == Integrate::kKeyframes);
  if (use_keyframes_) selector_.emplace(o_.keyframes);
  if (o_.output.write_depth && !pose_only_) {
    EnsureDirectory(out_ / "depth");
    io::Intrinsics intr = seq_.intrinsics();
    intr.depth_unit_m = o_.output.depth_unit_m;
    intr.num_frames = static_cast<int>(seq_.size());
    io::WriteIntrinsics(out_ / "intrinsics.yaml", intr);
    depth_writer_ = std::make_unique<DepthWriter>(o_.output.depth_unit_m, /*capacity=*/16);
  }
  if (tsdf_) depth_quantum_ = o_.map.tsdf.max_depth / 65535.0;
}

InferSummary FrameLoop::Run() {
  Stopwatch total;
  Start();
  ProgressBar bar("infer", static_cast<int64_t>(seq_.size()));
  StartFromFirstFrame();
  bar.Update(static_cast<int64_t>(first_ + 1));
  FrameBatch batch;
  while (ReadNextBatch(batch, bar)) ProcessBatch(batch, bar, total);
  bar.Finish();
  FinishScaleAndGraph();
  WriteTrajectory();
  WriteMap();
  summary_.seconds = total.Seconds();
  summary_.fps = summary_.frames / std::max(1e-9, summary_.seconds);
  summary_.keyframes = static_cast<int>(keyframe_frames_.size());
  WriteTiming();
  if (o_.output.write_report) WriteReport();
  LogDone();
  return summary_;
}

void FrameLoop::Start() {
  const size_t n = seq_.size();
  if (n == 0) throw Error(Str(seq_.path().string(), ": the sequence has no frames"));
  const Device device = o_.runtime.device;
  depth_ = depth::MakeDepthBackend(o_.depth, seq_, device);  // config errors before loading nets
  pose_source_ = MakePoseSource(o_.pose, seq_, device);
  pose_only_ = o_.PoseOnly();  // the backend `none` gives no depth
  fusion_mode_ = ChooseFusionMode(o_);
  rotation_.emplace(o_.ukf);
  log::Info("infer: ", seq_.path().string(), " (", n, " frames, ", seq_.intrinsics().width, "x",
            seq_.intrinsics().height, ") -> ", out_.string());
  log::Info("pose: ", pose_source_->Describe());
  log::Info("depth: ", depth_->name());
  if (pose_only_) {
    log::Info(
        "pose-only mode (depth.backend: none): the trajectory is the pose source's, with its "
        "translations UNSCALED (network units); no scale estimation, filter, pose graph "
        "or map");
  } else {
    const bool adaptive = o_.ukf.noise == NoiseMode::kAdaptive;
    log::Info(
        "translation: ",
        fusion_mode_ == FusionMode::kUkf
            ? Str("scale UKF (model ", NameOf(o_.ukf.model, kUkfModelNames), ", noise ",
                  NameOf(o_.ukf.noise, kNoiseModeNames),
                  adaptive ? ": estimated online from the inputs" : "", ")")
        : fusion_mode_ == FusionMode::kFeature ? std::string("the feature odometry's (no network)")
                                               : std::string(FusionModeName(fusion_mode_)),
        "; rotation: ",
        fusion_mode_ == FusionMode::kFeature ? "the feature odometry's"
        : o_.ukf.rotation == RotationSource::kFused
            ? (adaptive ? std::string("fused (noise estimated online)")
                        : Str("fused (network ", o_.ukf.rotation_sigma_deg, " deg, measurement ",
                              o_.ukf.measurement_rotation_sigma_deg, " deg per axis)"))
        : o_.ukf.rotation == RotationSource::kMeasured
            ? "the measured one, the network's where none"
            : "the network's",
        "; scale measurements: ", NameOf(o_.scale.method, kScaleMethodNames));
  }

  world_from_cam_.assign(n, Pose3::Identity());
  if (o_.output.write_steps) steps_.assign(n, StepRecord{});
  anchor_.assign(n, 0);
  kf_from_frame_.assign(n, Pose3::Identity());
  prev_of_.assign(n, 0);
  good_.assign(n, 0);
}

void FrameLoop::StartFromFirstFrame() {
  const size_t n = seq_.size();
  // The first good frame: the world frame.
  while (!ReadFrame(first_, prev_bgr_)) {
    if (++first_ == n)
      throw Error(Str(seq_.path().string(), ": no frame of the sequence could be read (",
                      summary_.skipped.size(), " skipped)"));
  }
  try {
    if (!pose_only_) {
      StageTimer::Scoped t(timer_, "depth");
      first_depth_ = depth_->Depth(first_, prev_bgr_);
    }
    if (o_.scene_lengths == SceneLengths::kFirstDepth && !pose_only_)
      TakeSceneLengths(first_depth_);
  } catch (...) {
    RethrowForFrame(seq_, first_);
  }
  BuildStages();
  try {
    prev_of_[first_] = first_;
    good_[first_] = 1;
    ProcessFrame(first_, prev_bgr_, Pose3::Identity());
  } catch (...) {
    RethrowForFrame(seq_, first_);
  }
  prev_good_ = first_;
  next_ = first_ + 1;
}

bool FrameLoop::ReadNextBatch(FrameBatch& b, ProgressBar& bar) {
  b = FrameBatch{};
  const size_t n = seq_.size();
  const size_t batch = static_cast<size_t>(o_.pose.batch);
  while (b.index.size() < batch && next_ < n) {
    const size_t k = next_++;
    cv::Mat bgr;
    if (!ReadFrame(k, bgr)) {
      bar.Update(static_cast<int64_t>(k + 1));
      continue;
    }
    b.prev_index.push_back(b.index.empty() ? prev_good_ : b.index.back());
    b.prev.push_back(b.cur.empty() ? prev_bgr_ : b.cur.back());
    b.index.push_back(k);
    b.cur.push_back(std::move(bgr));
  }
  return !b.index.empty();
}

void FrameLoop::ProcessBatch(const FrameBatch& b, ProgressBar& bar, const Stopwatch& total) {
  std::vector<Pose3> rel;
  try {
    StageTimer::Scoped t(timer_, "pose");
    rel = pose_source_->Estimate(b.prev_index, b.index, b.prev, b.cur);
  } catch (...) {
    RethrowForFrame(seq_, b.index.front());
  }
  if (rel.size() != b.index.size())
    throw Error(Str("pose source returned ", rel.size(), " poses for ", b.index.size(), " pairs"));
  try {
    DepthForBatch(b.index, b.cur);
  } catch (...) {
    RethrowForFrame(seq_, b.index.front());
  }
  for (size_t i = 0; i < b.index.size(); ++i) {
    const size_t k = b.index[i];
    try {
      prev_of_[k] = b.prev_index[i];
      good_[k] = 1;
      ProcessFrame(k, b.cur[i], rel[i]);
    } catch (...) {
      RethrowForFrame(seq_, k);
    }
    if (!pose_only_ && (k + 1) % kStateLogEvery == 0) {
      UpdateMemorySummary();
      LogState(k);
    }
    const double fps = static_cast<double>(k + 1) / std::max(1e-9, total.Seconds());
    bar.Update(static_cast<int64_t>(k + 1), Str(std::lround(fps * 10) / 10.0, " fps"));
  }
  prev_bgr_ = b.cur.back();
  prev_good_ = b.index.back();
}

void FrameLoop::FinishScaleAndGraph() {
  if (!pending_.empty()) {
    log::Warn(
        "no frame gave a scale measurement: the trajectory's translations are the pose "
        "source's times ukf.initial_scale (",
        o_.ukf.initial_scale, ")");
    FlushPending(1.0);
  }

  // Final optimisation of what the periodic ones left over.
  if (use_graph_ && (keyframes_since_opt_ > 0 || loop_since_opt_))
    Optimize("end of sequence", OptimizeScope::kWholeGraph);
}

void FrameLoop::WriteTrajectory() {
  const size_t n = seq_.size();
  // Trajectory: the good frames.
  summary_.frames = static_cast<int>(n - summary_.skipped.size());
  summary_.trajectory.reserve(static_cast<size_t>(summary_.frames));
  for (size_t i = 0; i < n; ++i) {
    if (!good_[i]) continue;
    io::StampedPose pose;
    pose.timestamp = seq_.Timestamp(i);
    pose.world_from_cam = world_from_cam_[i];
    summary_.trajectory.push_back(pose);
  }
  {
    StageTimer::Scoped t(timer_, "io");
    if (depth_writer_) depth_writer_->Finish();  // every depth PNG is written (or its error thrown)
    io::WriteTumTrajectory(out_ / "trajectory.txt", summary_.trajectory);
    if (o_.output.write_steps) {
      std::vector<char> written = good_;
      written[first_] = 0;
      WriteSteps(out_ / "steps.csv", steps_, written);
    }
    if (!summary_.skipped.empty()) {
      std::string text;
      for (const std::string& name : summary_.skipped_names) text += name + "\n";
      WriteFileAtomic(out_ / "skipped_frames.txt", text);
    }
  }
  if (const std::string line = fusion_->Summary(); !line.empty()) log::Info(line);
}

void FrameLoop::WriteMap() {
  // Map outputs.
  if (tsdf_) {
    // One output in memory at a time: the mesh is written and previewed and released before the
    // point cloud is extracted, and each PLY is streamed.
    {
      io::Mesh mesh;
      {
        StageTimer::Scoped t(timer_, "mesh");
        mesh = tsdf_->ExtractMesh();
      }
      summary_.mesh_vertices = mesh.vertices.size();
      summary_.mesh_triangles = mesh.triangles.size();
      StageTimer::Scoped t(timer_, "io");
      io::WritePly(out_ / "mesh.ply", mesh);
      if (o_.map.preview_width > 0) {
        PreviewOptions preview;
        preview.width = o_.map.preview_width;
        io::WriteImage(out_ / "preview.png", RenderPreview(mesh, preview));
      }
      if (mesh.triangles.empty()) log::Warn("the map is empty: mesh.ply has no triangles");
      log::Info("map: ", tsdf_->num_blocks(), " blocks, mesh ", mesh.vertices.size(), " vertices, ",
                mesh.triangles.size(), " triangles");
    }
    if (o_.output.write_cloud) {
      io::Mesh cloud;
      {
        StageTimer::Scoped t(timer_, "mesh");
        cloud = tsdf_->ExtractPointCloud();
      }
      StageTimer::Scoped t(timer_, "io");
      io::WritePly(out_ / "cloud.ply", cloud);
    }
  }
}

void FrameLoop::WriteTiming() {
  // timing.json
  nlohmann::ordered_json timing;
  timing["frames"] = summary_.frames;
  timing["total_s"] = summary_.seconds;
  timing["fps"] = summary_.fps;
  timing["depth_frames"] = summary_.depth_frames;  // frames whose depth was computed
  nlohmann::ordered_json stages = nlohmann::ordered_json::object();
  for (const char* stage : kInferStages) {
    const double s = timer_.TotalSeconds(stage);
    stages[stage] = {{"ms_per_frame", 1000.0 * s / summary_.frames}, {"total_s", s}};
  }
  timing["stages"] = stages;
  if (depth_writer_) {
    // The "io" stage counts the main thread's time only; the PNG encoding ran beside it.
    timing["depth_writer"] = {{"frames", depth_writer_->written()},
                              {"background_s", depth_writer_->write_seconds()}};
  }
  timing["skipped_frames"] = summary_.skipped_names;
  UpdateMemorySummary();
  timing["memory"] = {{"tsdf_blocks", summary_.tsdf_blocks},
                      {"tsdf_mb", summary_.tsdf_mb},
                      {"reintegration_frames", summary_.stored_frames},
                      {"reintegration_frames_peak", summary_.peak_stored_frames},
                      {"reintegration_mb", summary_.stored_mb},
                      {"scale_wait_frames_peak", summary_.peak_pending_frames},
                      {"frames_not_fused_unscaled", summary_.frames_not_fused_unscaled},
                      {"keyframes", keyframe_frames_.size()},
                      {"loop_edges", summary_.loop_edges},
                      {"loop_candidates", summary_.loop_candidates}};
  timing["scene_lengths"] = {{"mode", NameOf(o_.scene_lengths, kSceneLengthsNames)},
                             {"first_depth_median_m", summary_.scene_depth_median_m},
                             {"first_depth_p99_m", summary_.scene_depth_p99_m},
                             {"voxel_size_m", o_.map.tsdf.voxel_size},
                             {"max_depth_m", o_.map.tsdf.max_depth}};
  timing["run"] = {
      {"pose", pose_source_->Describe()},
      {"depth", depth_->name() + (o_.depth.weights.empty()
                                      ? std::string()
                                      : " (" + o_.depth.weights.filename().string() + ")")},
      {"translation", FusionModeName(fusion_mode_)},
      {"source_commit", SourceCommit()}};
  WriteFileAtomic(out_ / "timing.json", timing.dump(2) + "\n");
}

void FrameLoop::WriteReport() {
  Stopwatch report_watch;
  eval::RunReportOptions report;
  report.title = Str("BodySLAM run: ", seq_.path().filename().string());
  try {
    eval::WriteRunReport(out_, seq_, report);
  } catch (const std::exception& e) {
    // Every other output is written by now: a report that cannot be made must not fail the run.
    log::Warn("report.html not written: ", e.what());
    return;
  }
  log::Info("report: ", (out_ / "report.html").string(), " (", report_watch.Seconds(), " s)");
}

void FrameLoop::LogDone() const {
  std::string per_stage;
  for (const char* stage : kInferStages)
    per_stage +=
        Str(" ", stage, " ",
            std::lround(10000.0 * timer_.TotalSeconds(stage) / summary_.frames) / 10.0, " ms");
  log::Info("done: ", summary_.frames, " frames in ", summary_.seconds, " s (", summary_.fps,
            " fps); per frame:", per_stage);
  log::Info("scale measurements on ", summary_.measurements, " of ",
            std::max(0, summary_.frames - 1), " frame pairs (scale.every ", o_.scale.every,
            "); depth computed for ", summary_.depth_frames, " of ", summary_.frames, " frames; ",
            summary_.keyframes, " keyframes, ", summary_.loop_edges, " loop edges, ",
            summary_.optimizations, " optimisations, ", summary_.reintegrations,
            " re-integrations");
  if (!summary_.skipped.empty()) {
    std::string names;
    for (const std::string& name : summary_.skipped_names)
      names += (names.empty() ? "" : ", ") + name;
    log::Warn(summary_.skipped.size(), " frame(s) skipped (input.on_bad_frame: skip; listed in ",
              (out_ / "skipped_frames.txt").string(), "): ", names);
  }
}

void FrameLoop::ProcessFrame(size_t k, const cv::Mat& bgr, const Pose3& prev_from_cur_net) {
  // Depth.
  cv::Mat depth;
  // The pair that ends at k is measured when its number is a multiple of scale.every; frame k's
  // depth is needed now when the pair that starts at k will be (or the map fuses every frame).
  const size_t pair = k == first_ ? 0 : ++pairs_done_;
  const bool measure = estimator_ && k != first_ && PairMeasured(pair);
  if (!pose_only_ && (k == first_ || NeedsDepthNow(pair))) depth = DepthOf(k, bgr);

  // Scale measurement and translation.
  Eigen::Matrix3d t_cov = Eigen::Matrix3d::Zero();
  Pose3 M = Pose3::Identity();
  if (k != first_) {
    const Eigen::Vector3d u = prev_from_cur_net.translation();
    std::optional<Measurement> z;
    std::optional<Pose3> measured;  // the measurement's full prev_from_cur
    if (measure) {
      StageTimer::Scoped t(timer_, "scale");
      PreparedFrame cur = estimator_->Prepare(bgr, depth);
      // The network's step at the filter's scale: where a dense track starts, a guess.
      const Pose3 prior_cur_from_prev = geometry::InversePose(
          geometry::MakePose(prev_from_cur_net.linear(), fusion_->Scale() * u));
      const ScaleResult r = estimator_->Estimate(prev_prepared_, cur, &prior_cur_from_prev);
      if (r.measurement) {
        Measurement m;
        m.t_metric_prev_from_cur = r.measurement->prev_from_cur.translation();
        m.inliers = r.quality.inliers;
        m.inlier_ratio = r.quality.inlier_ratio;
        m.rmse_px = r.quality.rmse_px;
        // Where the estimator can compare poses on the images (dense): does the measurement
        // explain them better than the filter's prediction (its scale times the network's
        // translation, with the measured rotation)?
        const Pose3 predicted_prev_from_cur =
            geometry::MakePose(r.measurement->prev_from_cur.linear(), fusion_->Scale() * u);
        if (const auto costs =
                estimator_->ComparePoses(prev_prepared_, cur, r.measurement->cur_from_prev,
                                         geometry::InversePose(predicted_prev_from_cur)))
          m.beats_prediction = costs->a < costs->b;
        m.covariance = r.measurement->translation_covariance;
        z = m;
        measured = r.measurement->prev_from_cur;
        ++summary_.measurements;
      } else {
        log::Debug(seq_.FrameName(k), ": no scale measurement: ", r.reason);
      }
      prev_prepared_ = std::move(cur);
    } else if (estimator_ && !depth.empty()) {
      StageTimer::Scoped t(timer_, "scale");
      prev_prepared_ = estimator_->Prepare(bgr, depth);  // the next pair is measured
    }
    FusionStep step;
    {
      StageTimer::Scoped t(timer_, "ukf");
      // (F9): the rotation, fused with the measured one or the network's as it is.
      const Eigen::Matrix3d R_meas =
          measured ? Eigen::Matrix3d(measured->linear()) : Eigen::Matrix3d::Identity();
      FusionInput in;
      in.source = prev_from_cur_net;
      in.z = z;
      in.measured = measured;
      in.rotation = rotation_->Step(prev_from_cur_net.linear(), measured ? &R_meas : nullptr,
                                    z ? z->inliers : 0, z ? z->rmse_px : 0.0);
      step = fusion_->Step(in, seq_.FrameName(k));
    }
    t_cov = step.t_cov;
    step_rotation_sigma_ = step.rotation_sigma;
    log::Debug(seq_.FrameName(k), ": u ", u.transpose(), " | z ",
               z ? Str(z->t_metric_prev_from_cur.transpose(), " (", z->inliers, " inliers)")
                 : std::string("none"),
               " | t ", step.t.transpose());
    M = geometry::MakePose(step.R, step.t);
    if (!steps_.empty()) {
      StepRecord& rec = steps_[k];
      rec.source = prev_from_cur_net;
      rec.measured = measured;
      rec.inliers = z ? z->inliers : 0;
      rec.rmse_px = z ? z->rmse_px : 0.0;
      rec.scale = step.scale;
      rec.updated = step.updated;
    }
  } else if (estimator_) {
    StageTimer::Scoped t(timer_, "scale");
    prev_prepared_ = estimator_->Prepare(bgr, depth);
  }

  // Scale initialisation: until the first measurement has set the scale, frames are composed
  // with ukf.initial_scale and held back; then their translations are rescaled (exact: every
  // position scales with them) and they go through keyframes, graph and map in order.
  // Without any measurement for scale_wait_frames frames, the loop stops waiting (bounded
  // memory: each held frame keeps its image and depth).
  const bool ready = scale_wait_over_ || ScaleKnown();
  if (k != first_) world_from_cam_[k] = geometry::Orthonormalize(world_from_cam_[prev_of_[k]] * M);
  if (!ready) {
    pending_.push_back({k, bgr, depth, M, t_cov, step_rotation_sigma_});
    summary_.peak_pending_frames = std::max(summary_.peak_pending_frames, pending_.size());
    if (o_.scale_wait_frames > 0 && pending_.size() >= static_cast<size_t>(o_.scale_wait_frames)) {
      log::Warn(seq_.FrameName(k), ": no scale measurement in the first ", pending_.size(),
                " frames (scale_wait_frames): going on with ukf.initial_scale (",
                o_.ukf.initial_scale,
                "); translations stay in the pose source's units times "
                "that until a measurement comes");
      scale_wait_over_ = true;
      FlushPending(1.0);
    }
    return;
  }
  if (!pending_.empty()) {
    const double scale = fusion_->Scale();
    FlushPending(scale / o_.ukf.initial_scale);
    // The previous frame moved with the rescaling.
    world_from_cam_[k] = geometry::Orthonormalize(world_from_cam_[prev_of_[k]] * M);
  }
  PostPose(k, bgr, depth, M, t_cov, step_rotation_sigma_);
}

void FrameLoop::FlushPending(double ratio) {
  if (pending_.empty()) return;
  log::Info("scale: the first ", pending_.size(),
            " frame(s), composed before the first scale measurement, rescaled by ", ratio);
  for (PendingFrame& p : pending_) {
    p.M.translation() *= ratio;
    p.t_cov *= ratio * ratio;
    if (p.frame != first_)
      world_from_cam_[p.frame] = geometry::Orthonormalize(world_from_cam_[prev_of_[p.frame]] * p.M);
    PostPose(p.frame, p.bgr, p.depth, p.M, p.t_cov, p.rotation_sigma);
  }
  pending_.clear();
  pending_.shrink_to_fit();
}

void FrameLoop::PostPose(size_t k, const cv::Mat& bgr, const cv::Mat& depth, const Pose3& M,
                         const Eigen::Matrix3d& t_cov, double rotation_sigma) {
  processed_ = k;
  if (!steps_.empty()) steps_[k].used = M;
  if (k != first_ && use_keyframes_) edge_acc_.Add(M, StepCovariance(t_cov, rotation_sigma));

  // Keyframes, pose graph, anchors.
  const bool is_keyframe =
      use_keyframes_ && selector_->Consider(static_cast<int>(k), world_from_cam_[k]);
  const bool fused = tsdf_ && (o_.map.integrate == Integrate::kAll || is_keyframe);
  // A keyframe whose depth the scale did not need gets it now (loop detector, map).
  const cv::Mat d =
      depth.empty() && !pose_only_ && (is_keyframe || fused) ? DepthOf(k, bgr) : depth;
  if (is_keyframe) {
    Keyframe(k, bgr, d);  // sets the anchor of k (itself) before any optimisation
  } else if (use_keyframes_) {
    anchor_[k] = static_cast<int>(keyframe_frames_.size()) - 1;
    kf_from_frame_[k] =
        geometry::InversePose(world_from_cam_[keyframe_frames_.back()]) * world_from_cam_[k];
  }

  // Map.
  if (fused) Integrate(k, bgr, d);
}

bool FrameLoop::PairMeasured(size_t pair) const {
  return pair > 0 && pair % static_cast<size_t>(o_.scale.every) == 0;
}

bool FrameLoop::NeedsDepthNow(size_t pair) const {
  return o_.map.integrate == Integrate::kAll || (estimator_ && PairMeasured(pair + 1));
}

cv::Mat FrameLoop::DepthOf(size_t k, const cv::Mat& bgr) {
  cv::Mat depth;
  if (k == first_ && !first_depth_.empty()) {
    depth = std::move(first_depth_);  // computed before the stages were built
    first_depth_.release();
  } else if (auto it = batch_depth_.find(k); it != batch_depth_.end()) {
    depth = std::move(it->second);  // computed with its pose batch
    batch_depth_.erase(it);
  } else {
    StageTimer::Scoped t(timer_, "depth");
    depth = depth_->Depth(k, bgr);
  }
  if (depth.empty() || depth.size() != bgr.size() || depth.type() != CV_32FC1)
    throw Error(Str("the depth backend returned no CV_32F depth map of the frame's size"));
  ++summary_.depth_frames;
  if (depth_writer_) {
    StageTimer::Scoped t(timer_, "io");
    // A copy: the backend may reuse its buffer for the next frame.
    depth_writer_->Push(out_ / "depth" / (FrameStem(k) + ".png"), depth.clone());
  }
  return depth;
}

void FrameLoop::DepthForBatch(const std::vector<size_t>& frames, const std::vector<cv::Mat>& bgrs) {
  const size_t chunk = depth_->batch_size();
  if (pose_only_ || chunk <= 1) return;  // one frame at a time, when needed (DepthOf)
  std::vector<size_t> need;
  std::vector<cv::Mat> images;
  for (size_t i = 0; i < frames.size(); ++i) {
    if (NeedsDepthNow(pairs_done_ + i + 1)) {
      need.push_back(frames[i]);
      images.push_back(bgrs[i]);
    }
  }
  for (size_t start = 0; start < need.size(); start += chunk) {
    const size_t end = std::min(need.size(), start + chunk);
    const std::vector<size_t> ids(need.begin() + start, need.begin() + end);
    const std::vector<cv::Mat> ims(images.begin() + start, images.begin() + end);
    std::vector<cv::Mat> depths;
    {
      StageTimer::Scoped t(timer_, "depth");
      depths = depth_->DepthBatch(ids, ims);
    }
    for (size_t j = 0; j < ids.size() && j < depths.size(); ++j) batch_depth_[ids[j]] = depths[j];
  }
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
      summary_.loop_frames.emplace_back(keyframe_frames_[loop.old_id], k);
      loop_since_opt_ = true;
      log::Info(seq_.FrameName(k), ": loop closure keyframe ", loop.new_id, " (frame ", k,
                ") -> keyframe ", loop.old_id, " (frame ", keyframe_frames_[loop.old_id], "), ",
                loop.quality.inliers, " inliers");
    }
  }
  ++keyframes_since_opt_;
  if (loop_since_opt_) {
    Optimize("loop closure", OptimizeScope::kWholeGraph);
  } else if (keyframes_since_opt_ >= o_.graph.optimize_every) {
    Optimize("periodic", OptimizeScope::kWindow);
  }
}

void FrameLoop::Optimize(const char* why, OptimizeScope scope) {
  PoseGraphSummary s;
  {
    StageTimer::Scoped t(timer_, "posegraph");
    s = graph_.Optimize(o_.graph.pose_graph, scope);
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
    // or hangs from the last one, so the next step composes onto the corrected pose). Frames hang
    // from keyframes in order, so only those from the first keyframe the optimisation could move
    // on can have changed.
    const size_t first_moved =
        s.first_free_id > 0 && static_cast<size_t>(s.first_free_id) < keyframe_frames_.size()
            ? keyframe_frames_[s.first_free_id]
            : 0;
    for (size_t j = first_moved; j <= processed_; ++j)
      world_from_cam_[j] = geometry::Orthonormalize(kf_pose[anchor_[j]] * kf_from_frame_[j]);
    selector_->UpdateLastKeyframePose(kf_pose.back());
    if (loops_) loops_->UpdatePoses(poses);
  }
  if (!tsdf_ || map_full_) return;
  StageTimer::Scoped t(timer_, "tsdf");
  const double max_t = o_.map.reintegrate_translation;
  const double max_r = o_.map.reintegrate_rotation_deg * kDegToRad;
  for (IntegratedFrame& f : integrated_) {
    const Pose3& now = world_from_cam_[f.frame];
    if (geometry::TranslationDistance(now, f.world_from_cam) <= max_t &&
        geometry::RotationDistance(now, f.world_from_cam) <= max_r)
      continue;
    tsdf_->Reintegrate(DequantizeDepth(f.depth16, depth_quantum_), f.bgr, seq_.intrinsics(),
                       f.world_from_cam, now);
    f.world_from_cam = now;
    ++summary_.reintegrations;
  }
}

bool FrameLoop::ScaleKnown() const { return fusion_->ScaleKnown(); }

void FrameLoop::Integrate(size_t k, const cv::Mat& bgr, const cv::Mat& depth) {
  if (map_full_) return;
  if (!ScaleKnown()) {
    // Past scale_wait_frames without a measurement the poses are in the pose source's units: a
    // map fused with them would not be metric (and spreads over far more blocks than the scene).
    if (summary_.frames_not_fused_unscaled++ == 0)
      log::Warn(seq_.FrameName(k),
                ": not fused into the map: no scale measurement yet (the map "
                "is fused only with metric poses; frames are fused again from the first "
                "measurement on)");
    return;
  }
  StageTimer::Scoped t(timer_, "tsdf");
  const cv::Mat color = o_.map.tsdf.integrate_color ? bgr : cv::Mat();
  const int keep = o_.map.reintegrate_keep;
  if (use_graph_ && keep != 0) {
    // Fused with the depth it is kept as, so that a later re-integration removes exactly it.
    IntegratedFrame f{k, QuantizeDepth(depth, depth_quantum_), color.clone(), world_from_cam_[k]};
    tsdf_->Integrate(DequantizeDepth(f.depth16, depth_quantum_), f.bgr, seq_.intrinsics(),
                     f.world_from_cam);
    integrated_bytes_ += f.Bytes();
    integrated_.push_back(std::move(f));
    while (keep > 0 && integrated_.size() > static_cast<size_t>(keep)) {
      integrated_bytes_ -= integrated_.front().Bytes();
      integrated_.pop_front();
    }
    summary_.peak_stored_frames = std::max(summary_.peak_stored_frames, integrated_.size());
  } else {
    tsdf_->Integrate(depth, color, seq_.intrinsics(), world_from_cam_[k]);
  }
  const double cap = o_.map.max_memory_mb;
  if (cap > 0 && static_cast<double>(tsdf_->memory_bytes()) > cap * 1024.0 * 1024.0) {
    map_full_ = true;
    integrated_.clear();
    integrated_bytes_ = 0;
    log::Warn(seq_.FrameName(k), ": the map holds ", tsdf_->num_blocks(), " blocks (",
              std::lround(static_cast<double>(tsdf_->memory_bytes()) / (1024.0 * 1024.0)),
              " MB), more than map.max_memory_mb (", cap,
              "): no further frames are fused (wrong poses? a map this size is more than the "
              "scene needs unless map.max_memory_mb is set for it)");
  }
}

}  // namespace

InferSummary RunInfer(const InferOptions& options, const fs::path& sequence, const fs::path& out,
                      const fs::path& intrinsics) {
  options.Check();
  depth::CheckDepthWeightsExist(options.depth);  // before a long video is opened
  EnsureDirectory(out);
  LogFileGuard log_file(out / "log.txt");
  models::ApplyTorchRuntime(options.runtime);
  WriteResolvedConfig(out, options);
  FrameLoop loop(options, sequence, out, intrinsics);
  return loop.Run();
}

}  // namespace bodyslam::slam
