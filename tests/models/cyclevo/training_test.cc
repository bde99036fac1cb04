#include "bodyslam/models/cyclevo/training.h"

#include <fstream>
#include <sstream>

#include "bodyslam/core/error.h"
#include "bodyslam/core/file_util.h"
#include "support/test_support.h"
#include "tiny_config.h"

namespace bodyslam::cyclevo {
namespace {

using testing::PatternFrames;
using testing::TinyNetworkOptions;

std::vector<torch::Tensor> AllParameters(const CycleVONetworks& n) {
  std::vector<torch::Tensor> params = n.GeneratorParameters();
  for (const auto& p : n.d_a->parameters()) params.push_back(p);
  for (const auto& p : n.d_b->parameters()) params.push_back(p);
  return params;
}

bool SameParameters(const CycleVONetworks& a, const CycleVONetworks& b) {
  const auto pa = AllParameters(a), pb = AllParameters(b);
  if (pa.size() != pb.size()) return false;
  for (size_t i = 0; i < pa.size(); ++i) {
    if (!torch::equal(pa[i], pb[i])) return false;
  }
  return true;
}

// A fixed set of frame pairs, cycled through by step index.
std::pair<torch::Tensor, torch::Tensor> Batch(int step) {
  const double base = 0.5 * (step % 3);
  return {PatternFrames(2, 32, base), PatternFrames(2, 32, base + 1.0)};
}

TEST(CycleVOTraining, StepUpdatesEveryNetworkAndReportsItsTerms) {
  torch::manual_seed(31);
  CycleVONetworks nets(TinyNetworkOptions());
  CycleVOOptimizers optim(nets, OptimizerOptions{});
  std::vector<torch::Tensor> before;
  for (const auto& p : AllParameters(nets)) before.push_back(p.detach().clone());
  const auto [f1, f2] = Batch(0);
  const TrainStepResult r = TrainStep(nets, optim, f1, f2, LossOptions{});
  const auto after = AllParameters(nets);
  int unchanged = 0;
  for (size_t i = 0; i < after.size(); ++i) unchanged += torch::equal(after[i], before[i]);
  EXPECT_EQ(unchanged, 0) << "parameters untouched by the step";
  EXPECT_GT(r.total, 0.0);
  EXPECT_GT(r.discriminator_a, 0.0);
  EXPECT_GT(r.discriminator_b, 0.0);
  const LossOptions defaults;
  EXPECT_NEAR(r.total,
              r.adversarial_ab + r.adversarial_ba + defaults.lambda1 * r.image_cycle +
                  defaults.lambda2 * r.pose_cycle,
              1e-4 * r.total);
  EXPECT_EQ(r.Named().size(), 10u);
  EXPECT_EQ(r.Named().front().first, "loss_g");
  EXPECT_FALSE(r.fake2.requires_grad());
  EXPECT_EQ(r.rec1.sizes(), f1.sizes());
}

TEST(CycleVOTraining, LearningRateCanBeChanged) {
  CycleVONetworks nets(TinyNetworkOptions());
  CycleVOOptimizers optim(nets, OptimizerOptions{});
  optim.SetLearningRate(1e-5);
  for (auto* adam : {&optim.generators, &optim.d_a, &optim.d_b}) {
    for (auto& group : adam->param_groups()) {
      EXPECT_DOUBLE_EQ(static_cast<torch::optim::AdamOptions&>(group.options()).lr(), 1e-5);
    }
  }
}

// Save after k steps, load into freshly (differently) initialised networks and optimisers, and
// continue: the losses equal an uninterrupted run's exactly, as do the final weights.
TEST(CycleVOTraining, CheckpointRoundTripResumesExactly) {
  const std::filesystem::path dir = bodyslam::testing::TempDir("cyclevo_ckpt");
  const LossOptions loss;
  constexpr int kSteps = 4, kSplit = 2;

  // Pools of 3 fill after two batches of 2: the later steps draw from torch's RNG.
  constexpr int kPool = 3;
  torch::manual_seed(41);
  CycleVONetworks straight(TinyNetworkOptions());
  CycleVOOptimizers straight_optim(straight, OptimizerOptions{});
  CycleVOImagePools straight_pools(kPool);
  std::vector<double> straight_losses;
  for (int s = 0; s < kSteps; ++s) {
    const auto [f1, f2] = Batch(s);
    const TrainStepResult r = TrainStep(straight, straight_optim, f1, f2, loss, &straight_pools);
    straight_losses.push_back(r.total);
    straight_losses.push_back(r.discriminator_a);
  }

  torch::manual_seed(41);
  std::vector<double> resumed_losses;
  {
    CycleVONetworks first(TinyNetworkOptions());
    CycleVOOptimizers first_optim(first, OptimizerOptions{});
    CycleVOImagePools first_pools(kPool);
    for (int s = 0; s < kSplit; ++s) {
      const auto [f1, f2] = Batch(s);
      const TrainStepResult r = TrainStep(first, first_optim, f1, f2, loss, &first_pools);
      resumed_losses.push_back(r.total);
      resumed_losses.push_back(r.discriminator_a);
    }
    EXPECT_EQ(first_pools.a.size(), kPool);
    SaveCheckpoint(dir / "last.pt", first, first_optim,
                   {kSplit, 1, "loss:\n  lambda2: 10\n", "abc"}, &first_pools);
  }
  const torch::Tensor rng_expected = torch::rand({3});  // the draw right after the save
  torch::manual_seed(999);  // a different init and RNG state: the load must restore everything
  const NetworkOptions stored = ReadCheckpointNetworkOptions(dir / "last.pt");
  EXPECT_EQ(stored.encoder_widths, TinyNetworkOptions().encoder_widths);
  CycleVONetworks second(stored);
  CycleVOOptimizers second_optim(second, OptimizerOptions{});
  CycleVOImagePools second_pools(kPool);
  const CheckpointState state =
      LoadCheckpoint(dir / "last.pt", second, &second_optim, torch::kCPU, true, &second_pools);
  EXPECT_EQ(second_pools.a.size(), kPool);
  EXPECT_EQ(second_pools.b.size(), kPool);
  EXPECT_EQ(state.step, kSplit);
  EXPECT_EQ(state.epoch, 1);
  EXPECT_EQ(state.config_yaml, "loss:\n  lambda2: 10\n");
  EXPECT_EQ(state.trainer_state, "abc");
  EXPECT_TRUE(torch::equal(torch::rand({3}), rng_expected));  // RNG restored
  // That draw moved the RNG on (the pools draw from it): load once more to continue exactly.
  LoadCheckpoint(dir / "last.pt", second, &second_optim, torch::kCPU, true, &second_pools);
  for (int s = kSplit; s < kSteps; ++s) {
    const auto [f1, f2] = Batch(s);
    const TrainStepResult r = TrainStep(second, second_optim, f1, f2, loss, &second_pools);
    resumed_losses.push_back(r.total);
    resumed_losses.push_back(r.discriminator_a);
  }
  ASSERT_EQ(resumed_losses.size(), straight_losses.size());
  for (size_t i = 0; i < straight_losses.size(); ++i) {
    EXPECT_EQ(resumed_losses[i], straight_losses[i]) << "value " << i;
  }
  EXPECT_TRUE(SameParameters(second, straight));
}

TEST(CycleVOImagePool, FillsThenMixesOldAndNewImages) {
  torch::manual_seed(51);
  ImagePool pass(0);
  const torch::Tensor x = torch::rand({2, 3, 4, 4});
  EXPECT_TRUE(torch::equal(pass.Query(x), x));
  EXPECT_EQ(pass.size(), 0);

  ImagePool pool(4);
  std::vector<torch::Tensor> seen;  // every image ever given to the pool, [3, 4, 4] each
  for (int q = 0; q < 2; ++q) {     // filling: returned unchanged
    const torch::Tensor batch = torch::rand({2, 3, 4, 4});
    EXPECT_TRUE(torch::equal(pool.Query(batch), batch));
    for (int i = 0; i < 2; ++i) seen.push_back(batch[i]);
  }
  EXPECT_EQ(pool.size(), 4);
  int from_history = 0, fresh = 0;
  for (int q = 0; q < 20; ++q) {
    const torch::Tensor batch = torch::rand({2, 3, 4, 4});
    const torch::Tensor out = pool.Query(batch);
    for (int i = 0; i < 2; ++i) {
      if (torch::equal(out[i], batch[i])) {
        ++fresh;
      } else {
        bool found = false;
        for (const auto& s : seen) found = found || torch::equal(out[i], s);
        EXPECT_TRUE(found) << "a returned image that was never given to the pool";
        ++from_history;
      }
      seen.push_back(batch[i]);
    }
    EXPECT_EQ(pool.size(), 4);
  }
  // 40 draws at p = 1/2: both kinds occur (P(all one kind) = 2^-39).
  EXPECT_GT(from_history, 0);
  EXPECT_GT(fresh, 0);
}

TEST(CycleVOImagePool, SaveLoadKeepsTheHistory) {
  torch::manual_seed(52);
  ImagePool pool(3);
  pool.Query(torch::rand({3, 3, 4, 4}));
  torch::serialize::OutputArchive out;
  pool.Save(out);
  std::stringstream bytes;
  out.save_to(bytes);
  torch::serialize::InputArchive in;
  in.load_from(bytes);
  ImagePool copy(3);
  copy.Load(in, torch::kCPU, "test");
  EXPECT_EQ(copy.size(), 3);
  const torch::Tensor next = torch::rand({4, 3, 4, 4});
  torch::manual_seed(7);
  const torch::Tensor a = pool.Query(next);
  torch::manual_seed(7);
  const torch::Tensor b = copy.Query(next);
  EXPECT_TRUE(torch::equal(a, b));
  ImagePool small(2);
  bytes.seekg(0);
  torch::serialize::InputArchive in2;
  in2.load_from(bytes);
  EXPECT_THROW(small.Load(in2, torch::kCPU, "test"), Error);
}

TEST(CycleVOTraining, ResumeWithoutOptimiserStateDiverges) {
  // The optimiser state matters: without it the continued run differs (so the exact-resume test
  // above really checks that Adam's moments were restored).
  const std::filesystem::path dir = bodyslam::testing::TempDir("cyclevo_ckpt_noopt");
  torch::manual_seed(42);
  CycleVONetworks a(TinyNetworkOptions());
  CycleVOOptimizers a_optim(a, OptimizerOptions{});
  for (int s = 0; s < 2; ++s) {
    const auto [f1, f2] = Batch(s);
    TrainStep(a, a_optim, f1, f2, LossOptions{});
  }
  SaveCheckpoint(dir / "c.pt", a, a_optim, {});
  CycleVONetworks b(TinyNetworkOptions());
  CycleVOOptimizers fresh_optim(b, OptimizerOptions{});
  LoadCheckpoint(dir / "c.pt", b, nullptr, torch::kCPU);
  EXPECT_TRUE(SameParameters(a, b));
  const auto [f1, f2] = Batch(2);
  TrainStep(a, a_optim, f1, f2, LossOptions{});
  TrainStep(b, fresh_optim, f1, f2, LossOptions{});
  EXPECT_FALSE(SameParameters(a, b));
}

TEST(CycleVOTraining, LoadRejectsMissingForeignAndMismatchedFiles) {
  const std::filesystem::path dir = bodyslam::testing::TempDir("cyclevo_ckpt_bad");
  CycleVONetworks nets(TinyNetworkOptions());
  CycleVOOptimizers optim(nets, OptimizerOptions{});
  const auto message = [&](const std::filesystem::path& p) -> std::string {
    try {
      LoadCheckpoint(p, nets, &optim, torch::kCPU);
    } catch (const Error& e) {
      return e.what();
    }
    return "<no error>";
  };
  EXPECT_NE(message(dir / "missing.pt").find("missing.pt"), std::string::npos);
  WriteFileAtomic(dir / "garbage.pt", std::string("not a zip archive"));
  EXPECT_NE(message(dir / "garbage.pt").find("garbage.pt"), std::string::npos);
  {
    torch::serialize::OutputArchive other;
    other.write("x", torch::ones({2}));
    other.save_to((dir / "foreign.pt").string());
  }
  EXPECT_NE(message(dir / "foreign.pt").find("not a CycleVO training checkpoint"),
            std::string::npos);
  NetworkOptions wider = TinyNetworkOptions();
  wider.encoder_widths = {8, 16, 48};
  CycleVONetworks other(wider);
  CycleVOOptimizers other_optim(other, OptimizerOptions{});
  SaveCheckpoint(dir / "wider.pt", other, other_optim, {});
  EXPECT_NE(message(dir / "wider.pt").find("differ"), std::string::npos);
}

TEST(CycleVOTraining, SaveIsAtomic) {
  // Saving over an existing checkpoint replaces it whole; no temporary is left behind.
  const std::filesystem::path dir = bodyslam::testing::TempDir("cyclevo_ckpt_atomic");
  torch::manual_seed(43);
  CycleVONetworks nets(TinyNetworkOptions());
  CycleVOOptimizers optim(nets, OptimizerOptions{});
  SaveCheckpoint(dir / "last.pt", nets, optim, {1, 0, "", ""});
  SaveCheckpoint(dir / "last.pt", nets, optim, {2, 0, "", ""});
  int files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    ++files;
    EXPECT_EQ(entry.path().filename(), "last.pt");
  }
  EXPECT_EQ(files, 1);
  CycleVONetworks loaded(TinyNetworkOptions());
  EXPECT_EQ(LoadCheckpoint(dir / "last.pt", loaded, nullptr, torch::kCPU).step, 2);
  // Saving into a folder that does not exist fails naming the path and creates nothing.
  EXPECT_THROW(SaveCheckpoint(dir / "no" / "such" / "c.pt", nets, optim, {}), Error);
}

}  // namespace
}  // namespace bodyslam::cyclevo
