#include "bodyslam/training/trainer.h"

#include <ATen/CPUGeneratorImpl.h>
#include <torch/torch.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <map>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <random>
#include <regex>
#include <sstream>

#include "bodyslam/core/config.h"
#include "bodyslam/core/file_util.h"
#include "bodyslam/core/log.h"
#include "bodyslam/core/seed.h"
#include "bodyslam/core/source_commit.h"
#include "bodyslam/core/timer.h"
#include "bodyslam/io/image_io.h"
#include "bodyslam/models/cyclevo/fast_layers.h"
#include "bodyslam/models/cyclevo/losses.h"
#include "bodyslam/models/cyclevo/networks.h"
#include "bodyslam/models/cyclevo/winograd_conv.h"
#include "bodyslam/models/posenet/module_state.h"
#include "bodyslam/models/posenet/pose_network.h"
#include "bodyslam/models/posenet/tensor_convert.h"
#include "bodyslam/models/runtime/torch_device.h"
#include "bodyslam/models/runtime/torch_runtime.h"
#include "bodyslam/training/distributed.h"
#include "bodyslam/training/image_pool.h"
#include "bodyslam/training/pair_dataset.h"
#include "bodyslam/training/train_step.h"
#include "bodyslam/training/validation.h"

namespace bodyslam::training {
namespace fs = std::filesystem;
using cyclevo::Discriminator;
using cyclevo::Generator;

namespace {

// Everything a checkpoint holds.
struct TrainState {
  TrainState(const CycleVoTrainConfig& c, const torch::Device& d)
      : config(c),
        device(d),
        network(WithCrop(c.model, c.data.crop)),
        trainable(network, c.train, d) {}

  static cyclevo::NetworkOptions WithCrop(cyclevo::NetworkOptions network, int crop) {
    network.crop = crop;
    return network;
  }

  const CycleVoTrainConfig& config;
  torch::Device device;
  cyclevo::NetworkOptions network;
  CycleVoModels trainable;  // the networks, their optimisers and the image pools
  int64_t step = 0;
  double best_value = std::numeric_limits<double>::infinity();
  int64_t best_step = -1;
  int world_size = 1;  // ranks of the run that wrote the checkpoint (resume needs the same)

  // This rank's image pools as a serialized archive (ranks > 0 send them to rank 0).
  std::string PoolBytes() const {
    torch::serialize::OutputArchive archive;
    trainable.pool_a.Save(archive, "pool_A");
    trainable.pool_b.Save(archive, "pool_B");
    std::ostringstream out;
    archive.save_to(out);
    return out.str();
  }

  std::string NetworkYaml() const {
    struct Doc {
      cyclevo::NetworkOptions model;
      void Visit(OptionVisitor& v) { v.Section("model", model); }
    } doc{network};
    return ToYaml(doc, /*with_docs=*/false);
  }

  // What made these weights, in a few lines of YAML (`export` copies it into the pose file, and
  // `export` and `infer` print it): the source commit, the step, the objective's weights and the
  // data. The whole resolved config is stored beside it ("config").
  std::string Provenance() const {
    YAML::Emitter out;
    out << YAML::BeginMap;
    out << YAML::Key << "source_commit" << YAML::Value << SourceCommit();
    out << YAML::Key << "step" << YAML::Value << step;
    out << YAML::Key << "world_size" << YAML::Value << world_size;
    out << YAML::Key << "objective" << YAML::Value << YAML::Flow << YAML::BeginMap;
    out << YAML::Key << "translate" << YAML::Value
        << NameOf(config.model.translate, cyclevo::kTranslateNames);
    out << YAML::Key << "photometric_weight" << YAML::Value << config.loss.photometric_weight;
    out << YAML::Key << "lambda1" << YAML::Value << config.loss.lambda1;
    out << YAML::Key << "lambda2" << YAML::Value << config.loss.lambda2;
    out << YAML::Key << "adversarial_weight" << YAML::Value << config.loss.adversarial_weight;
    out << YAML::Key << "pair_weight" << YAML::Value << config.loss.pair_weight;
    out << YAML::Key << "identity_weight" << YAML::Value << config.loss.identity_weight;
    out << YAML::Key << "static_weight" << YAML::Value << config.loss.static_weight;
    out << YAML::EndMap;
    out << YAML::Key << "crop" << YAML::Value << config.data.crop;
    out << YAML::Key << "resize_shorter" << YAML::Value << config.data.resize_shorter;
    out << YAML::Key << "train" << YAML::Value << YAML::BeginSeq;
    for (const auto& source : config.data.train) out << source.string();
    out << YAML::EndSeq;
    out << YAML::Key << "val" << YAML::Value << YAML::BeginSeq;
    for (const auto& source : config.data.val) out << source.string();
    out << YAML::EndSeq;
    out << YAML::EndMap;
    return out.c_str();
  }

  // `rank_pools[r - 1]` holds rank r's PoolBytes() in a distributed run.
  void Save(const fs::path& file, const std::vector<std::string>& rank_pools = {}) const {
    torch::serialize::OutputArchive archive;
    archive.write("format", c10::IValue(std::string(models::kTrainCheckpointFormat)));
    archive.write("version", c10::IValue(models::kPoseFileVersion));
    archive.write("config", c10::IValue(ToYaml(config, /*with_docs=*/false)));
    archive.write("network", c10::IValue(NetworkYaml()));
    archive.write("crop", c10::IValue(static_cast<int64_t>(config.data.crop)));
    archive.write("resize_shorter", c10::IValue(static_cast<int64_t>(config.data.resize_shorter)));
    archive.write("step", c10::IValue(step));
    archive.write("best_value", c10::IValue(best_value));
    archive.write("best_step", c10::IValue(best_step));
    archive.write("provenance", c10::IValue(Provenance()));
    models::SaveModuleState(archive, "G_AB.", *trainable.g_ab);
    models::SaveModuleState(archive, "G_BA.", *trainable.g_ba);
    models::SaveModuleState(archive, "D_A.", *trainable.d_a);
    models::SaveModuleState(archive, "D_B.", *trainable.d_b);
    for (const auto& [key, opt] :
         {std::pair<const char*, torch::optim::Adam*>{"opt_G", trainable.opt_g.get()},
          {"opt_D_A", trainable.opt_d_a.get()},
          {"opt_D_B", trainable.opt_d_b.get()}}) {
      torch::serialize::OutputArchive sub;
      opt->save(sub);
      archive.write(key, sub);
    }
    trainable.pool_a.Save(archive, "pool_A");
    trainable.pool_b.Save(archive, "pool_B");
    archive.write("world_size", c10::IValue(static_cast<int64_t>(world_size)));
    for (size_t r = 0; r < rank_pools.size(); ++r) {
      const std::string& bytes = rank_pools[r];
      archive.write(Str("pools.rank", r + 1),
                    torch::from_blob(const_cast<char*>(bytes.data()),
                                     {static_cast<int64_t>(bytes.size())}, torch::kUInt8)
                        .clone());
    }
    {
      at::Generator generator = at::detail::getDefaultCPUGenerator();
      archive.write("rng.torch_cpu", generator.get_state());
    }
    models::SaveArchiveAtomic(archive, file);
  }

  void Load(const fs::path& file) {
    auto archive = models::OpenArchive(file);
    Load(archive, file, /*rank=*/0);
  }

  // Rank r > 0 takes its own image pools ("pools.rankR"); `file` only names the source.
  void Load(torch::serialize::InputArchive& archive, const fs::path& file, int rank) {
    const std::string format = models::ReadString(archive, "format", file);
    if (format != models::kTrainCheckpointFormat)
      throw Error(Str("'", file.string(), "' is not a CycleVO training checkpoint (", format, ")"));
    models::LoadModuleState(archive, "G_AB.", *trainable.g_ab, file);
    models::LoadModuleState(archive, "G_BA.", *trainable.g_ba, file);
    models::LoadModuleState(archive, "D_A.", *trainable.d_a, file);
    models::LoadModuleState(archive, "D_B.", *trainable.d_b, file);
    for (const auto& [key, opt] :
         {std::pair<const char*, torch::optim::Adam*>{"opt_G", trainable.opt_g.get()},
          {"opt_D_A", trainable.opt_d_a.get()},
          {"opt_D_B", trainable.opt_d_b.get()}}) {
      torch::serialize::InputArchive sub;
      if (!archive.try_read(key, sub))
        throw Error(Str("'", file.string(), "' has no optimiser state '", key, "'"));
      opt->load(sub);
    }
    if (rank == 0) {
      trainable.pool_a.Load(archive, "pool_A", file, device);
      trainable.pool_b.Load(archive, "pool_B", file, device);
    } else {
      torch::Tensor bytes;
      if (!archive.try_read(Str("pools.rank", rank), bytes))
        throw Error(Str("'", file.string(), "' has no image pools of rank ", rank));
      torch::serialize::InputArchive pools;
      pools.load_from(static_cast<const char*>(bytes.contiguous().data_ptr()),
                      static_cast<size_t>(bytes.numel()));
      trainable.pool_a.Load(pools, "pool_A", file, device);
      trainable.pool_b.Load(pools, "pool_B", file, device);
    }
    world_size = models::HasKey(archive, "world_size")
                     ? static_cast<int>(models::ReadInt(archive, "world_size", file))
                     : 1;
    step = models::ReadInt(archive, "step", file);
    best_value = models::ReadDouble(archive, "best_value", file);
    best_step = models::ReadInt(archive, "best_step", file);
    torch::Tensor rng;
    if (archive.try_read("rng.torch_cpu", rng)) {
      at::Generator generator = at::detail::getDefaultCPUGenerator();
      generator.set_state(rng);
    }
  }
};

// [3, H, W] in [-1, 1] -> BGR CV_8UC3.
cv::Mat ToBgr(const torch::Tensor& image) {
  torch::Tensor t = ((image.detach().cpu().clamp(-1, 1) + 1) * 127.5)
                        .round()
                        .to(torch::kUInt8)
                        .permute({1, 2, 0})
                        .contiguous();
  cv::Mat rgb(static_cast<int>(t.size(0)), static_cast<int>(t.size(1)), CV_8UC3, t.data_ptr());
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  return bgr;
}

// Rows per sample: f1 | fake2 | rec1 | f2 | fake1 | rec2 (real, generated, recovered).
void WriteSampleGrid(const fs::path& file, const torch::Tensor& f1, const torch::Tensor& f2,
                     const cyclevo::GeneratorLosses& g) {
  const int64_t n = std::min<int64_t>(4, f1.size(0));
  std::vector<cv::Mat> rows;
  for (int64_t i = 0; i < n; ++i) {
    std::vector<cv::Mat> cells = {ToBgr(f1[i]), ToBgr(g.fake2[i]), ToBgr(g.rec1[i]),
                                  ToBgr(f2[i]), ToBgr(g.fake1[i]), ToBgr(g.rec2[i])};
    cv::Mat row;
    cv::hconcat(cells, row);
    rows.push_back(row);
  }
  cv::Mat grid;
  cv::vconcat(rows, grid);
  const int scale = grid.cols < 512 ? 2 : 1;
  if (scale > 1) cv::resize(grid, grid, cv::Size(), scale, scale, cv::INTER_NEAREST);
  io::WriteImage(file, grid);
}

double Value(const torch::Tensor& t) { return t.defined() ? t.item<double>() : 0.0; }

const char* kCsvHeader =
    "step,epoch,lr,loss_G,adv_ab,adv_ba,cycle_img,cycle_pose,pose_rot,pose_trans,identity,"
    "loss_D_A,loss_D_B,photometric,pairs_per_s,seconds";

// Keeps the header and the rows of steps <= `step` (a resumed run rewrites what came after).
void TruncateCsv(const fs::path& file, int64_t step) {
  if (!fs::exists(file)) return;
  std::istringstream in(ReadFileToString(file));
  std::ostringstream out;
  std::string line;
  bool header = true;
  while (std::getline(in, line)) {
    if (header) {
      out << line << "\n";
      header = false;
      continue;
    }
    if (line.empty()) continue;
    const int64_t row_step = std::strtoll(line.c_str(), nullptr, 10);
    if (row_step <= step) out << line << "\n";
  }
  WriteFileAtomic(file, out.str());
}

std::string StepName(int64_t step) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "step_%07lld", static_cast<long long>(step));
  return buffer;
}

void PrunePeriodic(const fs::path& dir, int keep) {
  if (keep <= 0) return;
  std::vector<fs::path> files;
  const std::regex pattern("step_[0-9]{7}\\.pt");
  for (const auto& entry : fs::directory_iterator(dir))
    if (std::regex_match(entry.path().filename().string(), pattern)) files.push_back(entry.path());
  std::sort(files.begin(), files.end());
  for (size_t i = 0; i + keep < files.size(); ++i) fs::remove(files[i]);
}

uint64_t HashTensors(const std::vector<torch::Tensor>& tensors) {
  uint64_t hash = 1469598103934665603ull;  // FNV-1a 64
  for (const auto& t : tensors) {
    const torch::Tensor c = t.detach().cpu().contiguous();
    const auto* bytes = static_cast<const uint8_t*>(c.data_ptr());
    for (size_t i = 0; i < static_cast<size_t>(c.numel()) * c.element_size(); ++i) {
      hash ^= bytes[i];
      hash *= 1099511628211ull;
    }
  }
  return hash;
}

// What a step logs: this rank's losses, or in a distributed run their mean over the ranks (which is
// the loss of the global batch, every term being a mean over equal per-rank batches).
struct StepLosses {
  double total = 0, adv_ab = 0, adv_ba = 0, image_cycle = 0, pose_cycle = 0, pose_rotation = 0,
         pose_translation = 0, identity = 0, d_a = 0, d_b = 0, photometric = 0;
  std::vector<double> Values() const {
    return {total,    adv_ab, adv_ba, image_cycle, pose_cycle, pose_rotation, pose_translation,
            identity, d_a,    d_b,    photometric};
  }
};

// `bodyslam train` as named steps:
//   Trainer trainer(config, request);  // the device, the process group, the run folder
//   trainer.Run():  ResumeOrStart(); OpenData(); OpenLogs();
//                   while (step < end) { Step(); LogStep(); MaybeSample(); MaybeCheckpoint();
//                                        MaybeValidate(); }
//                   Finish();
// In a single-process run `group_` is null and every distributed branch is skipped.
class Trainer {
 public:
  Trainer(const CycleVoTrainConfig& config, const TrainRequest& request);
  TrainSummary Run();

 private:
  enum class StepResult { kApplied, kSkipped, kStopped };

  void PrepareRunFolder();
  void ResumeOrStart();
  void OpenData();
  void OpenLogs();
  StepResult Step();
  void LogStep();
  void MaybeSample();
  void MaybeCheckpoint();
  void MaybeValidate();
  void Finish();
  void Save(bool periodic);
  void ValidateAndKeepBest();
  double LearningRate() const;
  cyclevo::ViewGeometry Geometry(const PairBatch& batch) const;

  const CycleVoTrainConfig& config_;
  const TrainOptions& t_;
  const TrainRequest& request_;
  const fs::path run_, ckpt_dir_, samples_dir_, last_;
  torch::Device device_;
  std::unique_ptr<ProcessGroup> group_;
  int rank_ = 0, world_ = 1;
  bool is_main_ = true;
  TrainSummary summary_;

  std::optional<TrainState> state_;
  bool resumed_ = false;
  std::optional<PairDataset> dataset_;
  models::PoseInputSpec spec_;
  std::optional<ValidationSet> validation_;
  BestMetric criterion_ = BestMetric::kLoss;  // train.best_metric, or loss without data.val
  std::ofstream metrics_, val_metrics_;
  std::optional<PairLoader> loader_;
  std::optional<TrainStep> step_runner_;

  int64_t end_step_ = 0;
  int64_t saves_ = 0;  // names each save's transfers (every rank saves at the same points)
  double loss_sum_since_val_ = 0;
  int64_t loss_count_since_val_ = 0;
  std::optional<ProgressBar> progress_;
  Stopwatch watch_;
  bool stop_all_ = false;  // distributed: some rank was asked to stop (all stop at the same step)
  int64_t nonfinite_in_a_row_ = 0;
  // Norm layers with running statistics (model.norm: batch) follow rank 0's, as PyTorch's DDP
  // does (broadcast_buffers); each rank still normalises over its own batch (no SyncBatchNorm).
  std::vector<torch::Tensor> buffers_;
  // The last step's batch, outcome and logged losses.
  torch::Tensor f1_, f2_;
  int64_t epoch_ = 0;
  double lr_ = 0;
  cyclevo::GeneratorLosses g_;
  StepLosses losses_;
};

// Checks the config, applies runtime.* (threads, log level) and returns the device to train on.
torch::Device CheckAndApplyRuntime(const CycleVoTrainConfig& config) {
  config.Check();
  models::ApplyTorchRuntime(config.runtime);
  return models::ResolveDevice(config.runtime.device);
}

Trainer::Trainer(const CycleVoTrainConfig& config, const TrainRequest& request)
    : config_(config),
      t_(config.train),
      request_(request),
      run_(request.run_dir),
      ckpt_dir_(run_ / "checkpoints"),
      samples_dir_(run_ / "samples"),
      last_(ckpt_dir_ / "last.pt"),
      device_(CheckAndApplyRuntime(config)),
      spec_{config.data.crop, config.data.resize_shorter} {
  cyclevo::SetWinogradConvolutions(t_.conv3x3 == cyclevo::Conv3x3Kernel::kWinograd);
  cyclevo::SetFastLayers(t_.fast_layers);
  if (request.distributed)
    group_ = std::make_unique<ProcessGroup>(ReadDistributedEnv(), t_.distributed);
  rank_ = group_ ? group_->rank() : 0;
  world_ = group_ ? group_->world_size() : 1;
  is_main_ = rank_ == 0;
  if (!is_main_ && log::GetLevel() < log::Level::kWarning) log::SetLevel(log::Level::kWarning);
  if (is_main_) PrepareRunFolder();
  summary_.rank = rank_;
  summary_.world_size = world_;
}

TrainSummary Trainer::Run() {
  ResumeOrStart();
  OpenData();
  OpenLogs();
  if (is_main_) progress_.emplace("train", t_.steps, state_->step);
  watch_.Restart();
  end_step_ = request_.max_steps_this_run >= 0
                  ? std::min(t_.steps, state_->step + request_.max_steps_this_run)
                  : t_.steps;
  buffers_ = state_->trainable.Buffers();
  while (state_->step < end_step_) {
    const StepResult result = Step();
    if (result == StepResult::kStopped) {
      summary_.interrupted = true;
      break;
    }
    if (result == StepResult::kSkipped) continue;
    LogStep();
    MaybeSample();
    MaybeCheckpoint();
    MaybeValidate();
  }
  Finish();
  return summary_;
}

// Rank 0 only: the folders, less the temporary files of checkpoint writes that a kill -9
// interrupted (WriteFileAtomic's ".NAME.tmpPID_N": never complete, each the size of a checkpoint).
void Trainer::PrepareRunFolder() {
  EnsureDirectory(ckpt_dir_);
  EnsureDirectory(samples_dir_);
  for (const auto& entry : fs::directory_iterator(ckpt_dir_)) {
    const std::string name = entry.path().filename().string();
    if (name.size() > 1 && name[0] == '.' && name.find(".pt.tmp") != std::string::npos) {
      std::error_code ec;
      fs::remove(entry.path(), ec);
      if (!ec) log::Info("removed '", entry.path().string(), "', left by an interrupted write");
    }
  }
}

// The networks from train.seed, then rank 0 decides (resume or fresh) and reads the checkpoint; in
// a distributed run it sends the outcome and the checkpoint's bytes to the other ranks, which load
// the same state, and every rank starts from rank 0's parameters.
void Trainer::ResumeOrStart() {
  torch::manual_seed(static_cast<uint64_t>(t_.seed));
  state_.emplace(config_, device_);
  TrainState& state = *state_;
  std::string checkpoint_bytes;
  std::exception_ptr setup_error;
  if (is_main_) {
    try {
      if (request_.resume) {
        if (fs::exists(last_)) {
          state.Load(last_);
          resumed_ = true;
          if (state.world_size != world_)
            throw Error(Str(
                "'", last_.string(), "' was written by a run of ", state.world_size,
                " rank(s); resume it with the same number of ranks (WORLD_SIZE=", state.world_size,
                "), not ", world_, ": the pair shards and image pools depend on it"));
          log::Info("resuming from '", last_.string(), "' at step ", state.step);
          if (group_) checkpoint_bytes = ReadFileToString(last_);
        } else {
          log::Info("--resume: no checkpoint in '", ckpt_dir_.string(),
                    "' yet (killed before its first checkpoint?); starting fresh");
        }
      } else if (fs::exists(last_)) {
        throw UsageError(Str("'", run_.string(), "' already holds a run (", last_.string(),
                             "); pass --resume to continue it, or choose another --out"));
      }
      WriteResolvedConfig(run_, config_);
    } catch (...) {
      if (!group_) throw;
      setup_error = std::current_exception();
    }
  }
  if (group_) {
    const std::string status = group_->BroadcastBytes(setup_error ? "failed" : "ok");
    if (setup_error) std::rethrow_exception(setup_error);
    if (status != "ok")
      throw Error(Str("distributed: rank ", rank_,
                      ": rank 0 failed while setting up the run (its "
                      "error names the cause); stopping"));
    checkpoint_bytes = group_->BroadcastBytes(checkpoint_bytes);
    if (!is_main_ && !checkpoint_bytes.empty()) {
      torch::serialize::InputArchive archive;
      archive.load_from(checkpoint_bytes.data(), checkpoint_bytes.size());
      state.Load(archive, "rank 0's " + last_.string(), rank_);
      resumed_ = true;
    }
    checkpoint_bytes.clear();
    group_->Broadcast(state.trainable.Tensors());
  }
  state.world_size = world_;
  summary_.start_step = state.step;
}

// The training pairs, the validation sequences (rank 0), the loader and the step.
void Trainer::OpenData() {
  dataset_.emplace(config_.data.train, config_.data);
  validation_.emplace(is_main_ ? config_.data.val : std::vector<fs::path>{}, spec_);
  if (is_main_ && validation_->empty() && t_.best_metric != BestMetric::kLoss)
    log::Info("no data.val: best.pt follows the training loss (train.best_metric: ",
              NameOf(t_.best_metric, kBestMetricNames), " needs validation sequences)");
  criterion_ = validation_->empty() ? BestMetric::kLoss : t_.best_metric;
  log::Info("training CycleVO on ", dataset_->size(), " pairs from ", dataset_->num_sources(),
            " source(s); batch ", t_.batch_size, ", crop ", config_.data.crop, ", ", t_.steps,
            " steps, device ", device_.str());
  if (group_)
    log::Info("distributed: ", world_, " ranks x batch ", t_.batch_size, " = ",
              world_ * t_.batch_size, " pairs per step; rank 0 writes '", run_.string(), "'");
}

// metrics.csv and validation.csv, cut back to the step a resumed run continues from.
void Trainer::OpenLogs() {
  if (is_main_) {
    const fs::path csv = run_ / "metrics.csv";
    const fs::path val_csv = run_ / "validation.csv";
    TruncateCsv(csv, state_->step);
    TruncateCsv(val_csv, state_->step);
    const bool new_csv = !fs::exists(csv);
    metrics_.open(csv, std::ios::app);
    if (!metrics_) throw Error(Str("cannot write '", csv.string(), "'"));
    if (new_csv) metrics_ << kCsvHeader << "\n";
    const bool new_val_csv = !fs::exists(val_csv);
    val_metrics_.open(val_csv, std::ios::app);
    if (new_val_csv) val_metrics_ << "step,ate,rte,rre_deg,sequences\n";
  }
  loader_.emplace(*dataset_, t_.batch_size, static_cast<uint64_t>(t_.seed), state_->step, rank_,
                  world_);
  step_runner_.emplace(state_->trainable, config_.loss);
}

// train.lr, decayed linearly to 0 from train.decay_start to train.steps.
double Trainer::LearningRate() const {
  const int64_t step = state_->step;
  return t_.decay_start >= 0 && step >= t_.decay_start
             ? t_.lr *
                   (1.0 - static_cast<double>(step - t_.decay_start) / (t_.steps - t_.decay_start))
             : t_.lr;
}

// The batch's depth (in the network's translation unit) and intrinsics, for model.translate: depth.
cyclevo::ViewGeometry Trainer::Geometry(const PairBatch& batch) const {
  cyclevo::ViewGeometry geometry;
  if (!batch.has_depth()) return geometry;
  const double unit = config_.model.translation_unit_m;
  const auto depth = [&](const std::vector<float>& d) {
    return (torch::from_blob(const_cast<float*>(d.data()),
                             {batch.batch_size, 1, batch.height, batch.width}, torch::kFloat)
                .to(device_) /
            unit)
        .contiguous();
  };
  geometry.depth1 = depth(batch.prev_depth);
  geometry.depth2 = depth(batch.cur_depth);
  geometry.intrinsics = torch::from_blob(const_cast<float*>(batch.intrinsics.data()),
                                         {batch.batch_size, 4}, torch::kFloat)
                            .to(device_, /*non_blocking=*/false, /*copy=*/true);
  return geometry;
}

// One batch: the gradients, then (distributed) the ranks agree on the outcome and average the
// gradients, then the optimisers step, or the step is skipped when a loss or gradient is not
// finite (train.max_nonfinite_steps in a row stop the run).
Trainer::StepResult Trainer::Step() {
  TrainState& state = *state_;
  if (group_ && !buffers_.empty()) group_->Broadcast(buffers_);
  if (group_ ? stop_all_ : request_.stop_flag && request_.stop_flag->load())
    return StepResult::kStopped;
  const PairBatch batch = loader_->Next();
  epoch_ = batch.epoch;
  f1_ = models::CropsToTensor(batch.prev.data(), batch.batch_size, batch.height, batch.width,
                              device_);
  f2_ =
      models::CropsToTensor(batch.cur.data(), batch.batch_size, batch.height, batch.width, device_);
  const cyclevo::ViewGeometry geometry = Geometry(batch);
  lr_ = LearningRate();
  step_runner_->SetLearningRate(lr_);

  // Each rank has its own pools; rank 0's draws are those of a single-process run.
  const uint64_t pool_seed =
      MixSeed(static_cast<uint64_t>(t_.seed), state.step, 0x9001 + 2 * rank_);
  StepOutcome outcome = step_runner_->ComputeGradients(f1_, f2_, pool_seed, geometry);
  g_ = outcome.generator;
  bool finite = outcome.finite;
  if (finite)
    losses_ = {Value(g_.total),
               Value(g_.adversarial_ab),
               Value(g_.adversarial_ba),
               Value(g_.image_cycle),
               Value(g_.pose_cycle),
               Value(g_.pose_rotation),
               Value(g_.pose_translation),
               Value(g_.identity),
               Value(outcome.loss_d_a),
               Value(outcome.loss_d_b),
               Value(g_.photometric)};
  else
    losses_ = StepLosses{};
  if (group_) {
    // One small all-reduce agrees on the step's outcome (skip it if any rank saw a non-finite
    // value; stop if any rank was signalled) and averages the logged losses; then the gradients
    // of generators and discriminators are averaged (bucketed) before the optimiser steps.
    std::vector<double> stats = {finite ? 0.0 : 1.0,
                                 request_.stop_flag && request_.stop_flag->load() ? 1.0 : 0.0};
    for (double v : losses_.Values()) stats.push_back(v);
    torch::Tensor reduced = torch::tensor(stats, torch::kFloat64);
    group_->AllReduceSum({reduced});
    const auto r = reduced.accessor<double, 1>();
    finite = r[0] == 0;
    stop_all_ = r[1] > 0;
    losses_ = {r[2] / world_,  r[3] / world_,  r[4] / world_, r[5] / world_,
               r[6] / world_,  r[7] / world_,  r[8] / world_, r[9] / world_,
               r[10] / world_, r[11] / world_, r[12] / world_};
    if (finite) {
      std::vector<torch::Tensor> grads = step_runner_->DefinedGradients();
      group_->AllReduceMean(grads);
    }
  }
  if (!finite) {
    ++nonfinite_in_a_row_;
    ++summary_.skipped_nonfinite_steps;
    log::Warn("step ", state.step, ": non-finite loss or gradient (loss_G ", Value(g_.total),
              "); step skipped (", nonfinite_in_a_row_, " in a row)");
    step_runner_->Discard();
    if (nonfinite_in_a_row_ >= t_.max_nonfinite_steps)
      throw Error(
          Str("training stopped at step ", state.step, ": ", nonfinite_in_a_row_,
              " steps in a row had a non-finite loss or gradient (train.max_nonfinite_steps); "
              "the last good checkpoint is '",
              last_.string(), "'. Lower train.lr or check the data."));
    ++state.step;  // the batch is consumed, so the loader and the step count stay in step
    return StepResult::kSkipped;
  }
  nonfinite_in_a_row_ = 0;
  step_runner_->Apply();
  ++state.step;
  return StepResult::kApplied;
}

// metrics.csv every train.log_every steps (and at the last), and the progress line.
void Trainer::LogStep() {
  const int64_t step = state_->step;
  const double loss_g = losses_.total;
  summary_.last_generator_loss = loss_g;
  loss_sum_since_val_ += loss_g;
  ++loss_count_since_val_;
  const double seconds = watch_.Seconds();
  const int64_t pairs_per_step = static_cast<int64_t>(t_.batch_size) * world_;
  const double pairs_per_s =
      seconds > 0 ? static_cast<double>(step - summary_.start_step) * pairs_per_step / seconds : 0;
  if (is_main_ && (step % t_.log_every == 0 || step == end_step_)) {
    metrics_ << step << "," << epoch_ << "," << lr_ << "," << loss_g << "," << losses_.adv_ab << ","
             << losses_.adv_ba << "," << losses_.image_cycle << "," << losses_.pose_cycle << ","
             << losses_.pose_rotation << "," << losses_.pose_translation << "," << losses_.identity
             << "," << losses_.d_a << "," << losses_.d_b << "," << losses_.photometric << ","
             << pairs_per_s << "," << seconds << "\n";
    metrics_.flush();
  }
  if (progress_)
    progress_->Update(
        step, Str("G ", loss_g, " D ", losses_.d_a + losses_.d_b, " cyc ", losses_.image_cycle,
                  " pose ", losses_.pose_cycle, " | ", pairs_per_s, " pairs/s"));
}

void Trainer::MaybeSample() {
  if (is_main_ && t_.sample_every > 0 && state_->step % t_.sample_every == 0)
    WriteSampleGrid(samples_dir_ / (StepName(state_->step) + ".png"), f1_, f2_, g_);
}

void Trainer::MaybeCheckpoint() {
  if (state_->step % t_.checkpoint_every == 0) Save(/*periodic=*/true);
}

void Trainer::MaybeValidate() {
  if (is_main_ && t_.val_every > 0 && state_->step % t_.val_every == 0) ValidateAndKeepBest();
}

// last.pt (and, periodic, a step_NNNNNNN.pt copy, pruned to train.keep_checkpoints). In a
// distributed run ranks > 0 send their image pools to rank 0, which writes them into the file.
void Trainer::Save(bool periodic) {
  TrainState& state = *state_;
  if (group_) {
    const std::string key = Str("pools/", saves_++, "/");
    if (!is_main_) {
      group_->Put(key + std::to_string(rank_), state.PoolBytes());
      return;
    }
    std::vector<std::string> rank_pools;
    for (int r = 1; r < world_; ++r) rank_pools.push_back(group_->Take(key + std::to_string(r)));
    state.Save(last_, rank_pools);
  } else {
    state.Save(last_);
  }
  if (periodic) {
    // Through a temporary + rename like last.pt: a kill mid-copy leaves no partial step file.
    WriteFileAtomic(ckpt_dir_ / (StepName(state.step) + ".pt"), ReadFileToString(last_));
    PrunePeriodic(ckpt_dir_, t_.keep_checkpoints);
  }
}

// Scores the pose network on data.val (or takes the mean training loss since the last call, without
// it) and writes best.pt when the criterion improved.
void Trainer::ValidateAndKeepBest() {
  TrainState& state = *state_;
  double value;
  if (criterion_ == BestMetric::kLoss) {
    if (loss_count_since_val_ == 0) return;
    value = loss_sum_since_val_ / loss_count_since_val_;
  } else {
    torch::NoGradGuard no_grad;
    const ValidationScore score =
        validation_->Score([&](const uint8_t* prev, const uint8_t* cur, int n) {
          const torch::Tensor a = models::CropsToTensor(prev, n, spec_.crop, spec_.crop, device_);
          const torch::Tensor b = models::CropsToTensor(cur, n, spec_.crop, spec_.crop, device_);
          return models::PosesFromMatrices(state.trainable.g_ab->Pose(a, b).M);
        });
    summary_.has_validation = true;
    summary_.last_validation = score;
    val_metrics_ << state.step << "," << score.ate << "," << score.rte << "," << score.rre_deg
                 << "," << score.sequences << std::endl;
    log::Info("validation at step ", state.step, ": ATE ", score.ate, " RTE ", score.rte, " RRE ",
              score.rre_deg, " deg (Sim3-aligned rmse, mean of ", score.sequences, " sequence(s))");
    value = criterion_ == BestMetric::kAte   ? score.ate
            : criterion_ == BestMetric::kRte ? score.rte
                                             : score.rre_deg;
    if (value < state.best_value) summary_.best_validation = score;
  }
  loss_sum_since_val_ = 0;
  loss_count_since_val_ = 0;
  if (value < state.best_value) {
    state.best_value = value;
    state.best_step = state.step;
    state.Save(run_ / "best.pt");
    log::Info("best.pt <- step ", state.step, " (", NameOf(criterion_, kBestMetricNames), " ",
              value, ")");
  }
}

// The last checkpoint, validation and best.pt of a finished run; the ranks' parameter hashes
// compared; the frames the dataset skipped listed.
void Trainer::Finish() {
  TrainState& state = *state_;
  if (progress_) progress_->Finish();
  summary_.seconds = watch_.Seconds();
  summary_.final_step = state.step;
  summary_.pairs_per_second = summary_.seconds > 0 ? (state.step - summary_.start_step) *
                                                         static_cast<double>(t_.batch_size) *
                                                         world_ / summary_.seconds
                                                   : 0;
  const bool finished = state.step >= t_.steps;
  // (resumed implies last.pt exists; a fresh run that has not written it yet writes it now)
  if (state.step > summary_.start_step || (group_ ? !resumed_ : !fs::exists(last_))) {
    Save(/*periodic=*/finished);
    if (is_main_ && f1_.defined() && t_.sample_every > 0)
      WriteSampleGrid(samples_dir_ / (StepName(state.step) + ".png"), f1_, f2_, g_);
  }
  if (is_main_ && finished && (t_.val_every == 0 || state.step % t_.val_every != 0))
    ValidateAndKeepBest();
  if (is_main_ && finished && !fs::exists(run_ / "best.pt")) state.Save(run_ / "best.pt");
  if (group_ && !buffers_.empty()) group_->Broadcast(buffers_);
  summary_.parameter_hash = HashTensors(state.trainable.Tensors());
  if (group_) {
    const std::vector<uint64_t> hashes = group_->AllGather(summary_.parameter_hash);
    for (int r = 0; r < world_; ++r)
      if (hashes[r] != hashes[0])
        throw Error(Str("distributed: the ranks ended with different parameters (rank ", r,
                        " differs from rank 0): a bug, please report it"));
  }
  const auto skipped = dataset_->skipped();  // (ranks > 0 warned of theirs as they met them)
  if (is_main_ && !skipped.empty()) {
    std::ostringstream text;
    for (const auto& s : skipped) text << s << "\n";
    WriteFileAtomic(run_ / "skipped_frames.txt", text.str());
  }
  summary_.best_step = state.best_step;
  summary_.best_checkpoint = run_ / "best.pt";
}

}  // namespace

TrainSummary TrainCycleVo(const CycleVoTrainConfig& config, const TrainRequest& request) {
  return Trainer(config, request).Run();
}

}  // namespace bodyslam::training
