// Data-parallel training on c10d/Gloo over loopback, with real processes: the built `bodyslam`
// binary (`launch` and `train --distributed`), so each rank is a fresh process as in production.
#include "bodyslam/training/distributed.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <torch/torch.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <thread>

#include "bodyslam/core/config.h"
#include "bodyslam/core/file_util.h"
#include "bodyslam/sim/synth.h"
#include "bodyslam/training/trainer.h"
#include "support/test_support.h"
#include "support/tiny_training_data.h"

extern char** environ;

namespace bodyslam::training {
namespace {
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

fs::path Binary() { return fs::path(BODYSLAM_BINARY_DIR) / "bodyslam"; }

// 18 frames -> 17 pairs: with 4 pairs per global step, 4 steps per epoch (one pair dropped).
const fs::path& SyntheticSequence() { return testing::TinySyntheticSequence(18, /*seed=*/5); }

// A tiny network, no image pool (per-rank pools cannot equal one pool over the union batch), no
// samples or validation; a checkpoint after every step so every step can be compared. No norm
// layers: the bias of a conv feeding a non-affine InstanceNorm has an analytically zero gradient,
// and Adam turns its rounding noise (which differs with the summation order) into +-lr steps, so
// such biases would differ by ~2 lr between equivalent runs while changing nothing they compute.
fs::path WriteTinyConfig(const fs::path& dir, int batch_size, int64_t steps, double timeout_s) {
  CycleVoTrainConfig c = testing::TinyTrainConfig(SyntheticSequence());
  c.model.norm = cyclevo::Norm::kNone;
  c.train.batch_size = batch_size;
  c.train.steps = steps;
  c.train.pool_size = 0;
  c.train.sample_every = 0;
  c.train.checkpoint_every = 1;
  c.train.keep_checkpoints = 0;
  c.train.val_every = 0;
  c.train.best_metric = BestMetric::kLoss;
  c.train.distributed.timeout_s = timeout_s;
  const fs::path file = dir / Str("tiny_b", batch_size, ".yaml");
  WriteFileAtomic(file, ToYaml(c, /*with_docs=*/false));
  return file;
}

// fork + exec of `bodyslam args...` with extra environment variables, stdout+stderr to `log`.
pid_t Spawn(const std::vector<std::string>& args, const std::vector<std::string>& env,
            const fs::path& log) {
  std::vector<std::string> argv_s = {Binary().string()};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<std::string> env_s;
  for (char** e = environ; *e; ++e) env_s.push_back(*e);
  env_s.insert(env_s.end(), env.begin(), env.end());
  std::vector<char*> argv, envp;
  for (auto& a : argv_s) argv.push_back(a.data());
  for (auto& e : env_s) envp.push_back(e.data());
  argv.push_back(nullptr);
  envp.push_back(nullptr);
  const std::string log_s = log.string();
  const pid_t pid = ::fork();
  if (pid == 0) {
    const int fd = ::open(log_s.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(fd, 1);
    ::dup2(fd, 2);
    ::execve(argv[0], argv.data(), envp.data());
    ::_exit(127);
  }
  return pid;
}

// Exit code (128 + signal when killed), or -1 when `pid` is still running after `limit`.
int WaitFor(pid_t pid, std::chrono::duration<double> limit) {
  const auto end = Clock::now() + limit;
  for (;;) {
    int status = 0;
    if (::waitpid(pid, &status, WNOHANG) == pid)
      return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    if (Clock::now() > end) return -1;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

int RunBodyslam(const std::vector<std::string>& args, const fs::path& log, double limit_s = 120) {
  const pid_t pid = Spawn(args, {}, log);
  const int code = WaitFor(pid, std::chrono::duration<double>(limit_s));
  if (code == -1) {
    ::kill(pid, SIGKILL);
    ::waitpid(pid, nullptr, 0);
  }
  return code;
}

// A port that is free now (bind to 0, read it back).
int FreePort() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof(a);
  ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a));
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  ::close(fd);
  return ntohs(a.sin_port);
}

std::map<std::string, torch::Tensor> NetworkTensors(const fs::path& checkpoint) {
  torch::serialize::InputArchive archive;
  archive.load_from(checkpoint.string());
  std::map<std::string, torch::Tensor> out;
  for (const std::string& key : archive.keys()) {
    if (key.rfind("G_AB.", 0) != 0 && key.rfind("G_BA.", 0) != 0 && key.rfind("D_A.", 0) != 0 &&
        key.rfind("D_B.", 0) != 0)
      continue;
    torch::Tensor t;
    archive.read(key, t);
    out[key] = t;
  }
  return out;
}

// Largest absolute difference over all network tensors (both files must hold the same keys).
double MaxDifference(const fs::path& a, const fs::path& b) {
  const auto ta = NetworkTensors(a), tb = NetworkTensors(b);
  EXPECT_EQ(ta.size(), tb.size());
  EXPECT_GT(ta.size(), 10u);
  double worst = 0;
  for (const auto& [key, t] : ta) {
    auto it = tb.find(key);
    if (it == tb.end()) {
      ADD_FAILURE() << key << " missing in " << b;
      continue;
    }
    worst = std::max(worst, (t - it->second).abs().max().item<double>());
  }
  return worst;
}

std::vector<std::string> Lines(const fs::path& file) {
  std::istringstream in(ReadFileToString(file));
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

double Column(const std::string& row, int index) {
  std::stringstream ss(row);
  std::string col;
  for (int i = 0; i <= index; ++i) std::getline(ss, col, ',');
  return std::stod(col);
}

fs::path StepCheckpoint(const fs::path& run, int step) {
  char name[32];
  std::snprintf(name, sizeof(name), "step_%07d.pt", step);
  return run / "checkpoints" / name;
}

TEST(Distributed, TwoRanksMatchOneProcessOnTheUnionBatch) {
  const fs::path dir = testing::TempDir();
  const int kSteps = 5;  // crosses the epoch boundary (4 global steps per epoch)
  const fs::path per_rank = WriteTinyConfig(dir, /*batch_size=*/2, kSteps, /*timeout_s=*/60);
  const fs::path single = WriteTinyConfig(dir, /*batch_size=*/4, kSteps, 60);

  // Two ranks (batch 2 each), run in two parts to cover resume: steps 1-3, then 4-5.
  const fs::path ddp = dir / "ddp";
  ASSERT_EQ(RunBodyslam({"launch", "--nproc", "2", "--", "train", "--config", per_rank.string(),
                         "--out", ddp.string(), "--set", "train.steps=3"},
                        dir / "ddp_a.log"),
            0)
      << ReadFileToString(dir / "ddp_a.log");
  ASSERT_EQ(RunBodyslam({"launch", "--nproc", "2", "--", "train", "--config", per_rank.string(),
                         "--out", ddp.string(), "--resume"},
                        dir / "ddp_b.log"),
            0)
      << ReadFileToString(dir / "ddp_b.log");
  // Both ranks printed the hash of their final parameters: bit-identical.
  const std::string log = ReadFileToString(dir / "ddp_b.log");
  std::smatch m0, m1;
  ASSERT_TRUE(std::regex_search(
      log, m0, std::regex(R"(\[rank 0\] rank 0 of 2: parameters fnv1a64 ([0-9a-f]{16}))")))
      << log;
  ASSERT_TRUE(std::regex_search(
      log, m1, std::regex(R"(\[rank 1\] rank 1 of 2: parameters fnv1a64 ([0-9a-f]{16}))")))
      << log;
  EXPECT_EQ(m0[1].str(), m1[1].str());

  // One process, batch 4 = the union of the ranks' batches in the same pair order.
  const fs::path one = dir / "single";
  ASSERT_EQ(RunBodyslam({"train", "--config", single.string(), "--out", one.string()},
                        dir / "single.log"),
            0)
      << ReadFileToString(dir / "single.log");

  // Gradients averaged over equal per-rank batches = the gradient of the union batch's mean loss:
  // the same parameters after every step up to float rounding (summation order differs; measured
  // <= 5e-6 here), while each Adam step moves a parameter by up to lr = 2e-4.
  const double kTolerance = 2e-5;
  for (int step = 1; step <= kSteps; ++step) {
    const double diff = MaxDifference(StepCheckpoint(ddp, step), StepCheckpoint(one, step));
    EXPECT_LT(diff, kTolerance) << "step " << step;
  }
  EXPECT_GT(MaxDifference(StepCheckpoint(one, 1), StepCheckpoint(one, kSteps)), 20 * kTolerance);
  // Rank 0 logs the mean loss over the ranks: the union batch's loss.
  const auto a = Lines(ddp / "metrics.csv"), b = Lines(one / "metrics.csv");
  ASSERT_EQ(a.size(), static_cast<size_t>(kSteps + 1));
  ASSERT_EQ(b.size(), a.size());
  for (size_t i = 1; i < a.size(); ++i)
    for (int col : {3, 6, 7, 11, 12})  // loss_G, cycle_img, cycle_pose, loss_D_A, loss_D_B
      EXPECT_NEAR(Column(a[i], col), Column(b[i], col), 1e-4 * (1 + std::abs(Column(b[i], col))))
          << "row " << i << " column " << col;

  // The checkpoint of a 2-rank run does not resume in a single process.
  const fs::path wrong = dir / "wrong.log";
  EXPECT_EQ(RunBodyslam({"train", "--config", per_rank.string(), "--out", ddp.string(), "--resume",
                         "--set", "train.steps=7"},
                        wrong),
            1);
  EXPECT_NE(ReadFileToString(wrong).find("same number of ranks"), std::string::npos)
      << ReadFileToString(wrong);
}

// Starts two `train --distributed` ranks directly (not through launch, which would stop the
// survivor itself), waits until they train, then applies `signal` to rank 1 and returns how long
// rank 0 took to exit, its exit code and its output.
struct Survivor {
  int code = -1;
  double seconds = 0;
  std::string output;
};
Survivor HurtRankOne(const fs::path& dir, int signal, double timeout_s) {
  const fs::path config = WriteTinyConfig(dir, 2, /*steps=*/1000000, timeout_s);
  const fs::path run = dir / "run";
  const int port = FreePort();
  std::vector<pid_t> pids;
  for (int r = 0; r < 2; ++r)
    pids.push_back(Spawn({"train", "--distributed", "--config", config.string(), "--out",
                          run.string(), "--set", "train.checkpoint_every=1000000"},
                         {Str("RANK=", r), "WORLD_SIZE=2", Str("LOCAL_RANK=", r),
                          "MASTER_ADDR=127.0.0.1", Str("MASTER_PORT=", port)},
                         dir / Str("rank", r, ".log")));
  // Training has started once rank 0 logged a few steps.
  const auto start_deadline = Clock::now() + std::chrono::seconds(90);
  while (Clock::now() < start_deadline &&
         (!fs::exists(run / "metrics.csv") || Lines(run / "metrics.csv").size() < 4))
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  Survivor s;
  if (Lines(run / "metrics.csv").size() >= 4) {
    ::kill(pids[1], signal);
    const auto t0 = Clock::now();
    s.code = WaitFor(pids[0], std::chrono::duration<double>(timeout_s + 30));
    s.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  }
  for (pid_t pid : pids) {
    ::kill(pid, SIGKILL);
    ::waitpid(pid, nullptr, 0);
  }
  s.output = ReadFileToString(dir / "rank0.log");
  return s;
}

TEST(Distributed, KilledRankEndsTheOtherWithAnError) {
  const double kTimeout = 5;
  const Survivor s = HurtRankOne(testing::TempDir(), SIGKILL, kTimeout);
  EXPECT_EQ(s.code, 1) << s.output;
  EXPECT_LT(s.seconds, kTimeout) << s.output;
  EXPECT_NE(s.output.find("distributed: rank 0 of 2"), std::string::npos) << s.output;
}

TEST(Distributed, HungRankEndsTheOtherAfterTheTimeout) {
  // A stopped (not dead) peer keeps its sockets open: only the timeout can end the wait.
  const double kTimeout = 3;
  const Survivor s = HurtRankOne(testing::TempDir(), SIGSTOP, kTimeout);
  EXPECT_EQ(s.code, 1) << s.output;
  EXPECT_LT(s.seconds, kTimeout + 5) << s.output;
  EXPECT_NE(s.output.find("train.distributed.timeout_s = 3 s"), std::string::npos) << s.output;
}

TEST(Distributed, EnvironmentIsTorchrunsAndChecked) {
  ::setenv("RANK", "1", 1);
  ::setenv("WORLD_SIZE", "2", 1);
  ::unsetenv("LOCAL_RANK");
  ::setenv("MASTER_ADDR", "10.0.0.7", 1);
  ::setenv("MASTER_PORT", "29555", 1);
  const DistributedEnv env = ReadDistributedEnv();
  EXPECT_EQ(env.rank, 1);
  EXPECT_EQ(env.world_size, 2);
  EXPECT_EQ(env.local_rank, 1);
  EXPECT_EQ(env.master_addr, "10.0.0.7");
  EXPECT_EQ(env.master_port, 29555);
  ::setenv("RANK", "2", 1);
  EXPECT_THROW(ReadDistributedEnv(), UsageError);
  ::unsetenv("RANK");
  EXPECT_THROW(ReadDistributedEnv(), UsageError);
  DistributedOptions nccl;
  nccl.backend = CollectiveBackend::kNccl;
  try {
    ProcessGroup group(DistributedEnv{}, nccl);
    ADD_FAILURE() << "nccl accepted";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.key(), "train.distributed.backend");
  }
}

}  // namespace
}  // namespace bodyslam::training
