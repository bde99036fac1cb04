// `bodyslam export --torchscript`: the TorchScript module computes what PoseEstimator computes,
// from C++ (torch::jit::load) and from Python (Debian's python3-torch, when installed).
#include "bodyslam/models/posenet/torchscript_export.h"

#include <gtest/gtest.h>
#include <torch/script.h>
#include <torch/torch.h>

#include <cstdlib>
#include <fstream>

#include "bodyslam/core/config.h"
#include "bodyslam/core/error.h"
#include "bodyslam/models/cyclevo/networks.h"
#include "bodyslam/models/posenet/module_state.h"
#include "bodyslam/models/posenet/pose_network.h"
#include "bodyslam/models/posenet/tensor_convert.h"
#include "pose_test_network.h"
#include "support/test_support.h"

namespace bodyslam::models {
namespace {
namespace fs = std::filesystem;

using testing::Net;
using testing::NetworkDoc;

// A pose file with random weights (and random batch-norm statistics) for `norm`.
fs::path MakePoseFile(const fs::path& dir, const std::string& norm) {
  cyclevo::NetworkOptions o;
  o.crop = 32;
  o.encoder_widths = {8, 16, 32};
  o.pose_conv_width = 16;
  o.pose_hidden = 12;
  o.norm = ValueOf(norm, cyclevo::kNormNames, "norm");
  Net net(o);
  {
    torch::NoGradGuard no_grad;
    for (auto& p : net.parameters()) p.copy_(torch::randn_like(p) * 0.3);
    for (auto& b : net.named_buffers()) {
      if (b.key().find("running_var") != std::string::npos) b.value().uniform_(0.5, 2.0);
      if (b.key().find("running_mean") != std::string::npos) b.value().uniform_(-0.2, 0.2);
    }
  }
  NetworkDoc doc{o};
  torch::serialize::OutputArchive archive;
  archive.write("format", c10::IValue(std::string(kPoseFileFormat)));
  archive.write("version", c10::IValue(kPoseFileVersion));
  archive.write("network", c10::IValue(ToYaml(doc, false)));
  archive.write("crop", c10::IValue(int64_t{32}));
  archive.write("resize_shorter", c10::IValue(int64_t{40}));
  SaveModuleState(archive, "", net);
  const fs::path file = dir / ("pose_" + norm + ".pt");
  SaveArchiveAtomic(archive, file);
  return file;
}

torch::Tensor RandomCrops(int n, std::vector<uint8_t>& bytes) {
  bytes.resize(static_cast<size_t>(n) * 32 * 32 * 3);
  const torch::Tensor r =
      torch::randint(0, 256, {static_cast<int64_t>(bytes.size())}, torch::kInt32);
  for (size_t i = 0; i < bytes.size(); ++i) bytes[i] = static_cast<uint8_t>(r[i].item<int>());
  return CropsToTensor(bytes.data(), n, 32, 32, torch::kCPU);
}

class TorchScriptExport : public ::testing::TestWithParam<std::string> {};

TEST_P(TorchScriptExport, ScriptedModuleMatchesThePoseEstimator) {
  torch::manual_seed(3);
  const fs::path dir = bodyslam::testing::TempDir();
  const fs::path pose_file = MakePoseFile(dir, GetParam());
  const fs::path out = dir / "exported.pt";
  ExportPoseNetwork(pose_file, out, /*torchscript=*/true);
  const fs::path script_file = TorchScriptPathFor(out);
  ASSERT_EQ(script_file, dir / "exported.torchscript.pt");
  ASSERT_TRUE(fs::exists(script_file));
  ASSERT_FALSE(fs::exists(fs::path(script_file.string() + ".tmp")));

  torch::jit::Module script = torch::jit::load(script_file.string());
  EXPECT_EQ(script.attr("crop").toInt(), 32);
  EXPECT_EQ(script.attr("resize_shorter").toInt(), 40);
  EXPECT_EQ(script.attr("format").toStringRef(), kTorchScriptFormat);

  const int n = 5;
  std::vector<uint8_t> prev_bytes, cur_bytes;
  const torch::Tensor prev = RandomCrops(n, prev_bytes), cur = RandomCrops(n, cur_bytes);
  torch::Tensor M;
  {
    c10::InferenceMode guard;
    M = script.forward({prev, cur}).toTensor();
  }
  ASSERT_EQ(M.sizes(), (std::vector<int64_t>{n, 4, 4}));

  PoseEstimator estimator = PoseEstimator::Load(out);
  const auto poses = estimator.EstimateCropped(prev_bytes.data(), cur_bytes.data(), n);
  // The network is not trivial: the outputs differ between samples and from the identity.
  EXPECT_GT((M[0] - M[1]).abs().max().item<double>(), 1e-3);
  EXPECT_GT((M[0] - torch::eye(4)).abs().max().item<double>(), 1e-2);
  for (int i = 0; i < n; ++i) {
    const Eigen::Matrix4d expected = poses[i].matrix();
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c)
        EXPECT_NEAR(M[i][r][c].item<double>(), expected(r, c), 2e-5) << "sample " << i;
  }

  // From Python, when Debian's python3-torch is there: the same numbers.
  const char* python = "/usr/bin/python3";
  if (std::system((std::string(python) + " -c 'import torch' 2>/dev/null").c_str()) != 0) {
    std::cout << "[ SKIPPED part ] /usr/bin/python3 has no torch (apt-get install python3-torch)\n";
    return;
  }
  auto write_raw = [&](const fs::path& f, const torch::Tensor& t) {
    const torch::Tensor c = t.contiguous().to(torch::kFloat32);
    std::ofstream(f, std::ios::binary)
        .write(reinterpret_cast<const char*>(c.data_ptr<float>()), c.numel() * sizeof(float));
  };
  write_raw(dir / "prev.f32", prev);
  write_raw(dir / "cur.f32", cur);
  write_raw(dir / "M.f32", M);
  std::ofstream(dir / "check.py") << R"(import array, sys, torch
d = sys.argv[1]
def load(name, shape):
    a = array.array('f'); a.frombytes(open(d + '/' + name, 'rb').read())
    return torch.tensor(a).reshape(shape)
m = torch.jit.load(d + '/exported.torchscript.pt')
n = 5
with torch.no_grad():
    M = m(load('prev.f32', [n, 3, m.crop, m.crop]), load('cur.f32', [n, 3, m.crop, m.crop]))
err = (M - load('M.f32', [n, 4, 4])).abs().max().item()
print('max abs difference', err, 'crop', m.crop)
sys.exit(0 if err < 1e-5 and m.crop == 32 else 1)
)";
  const std::string cmd = Str(python, " ", (dir / "check.py").string(), " ", dir.string());
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
}

INSTANTIATE_TEST_SUITE_P(Norms, TorchScriptExport, ::testing::Values("instance", "batch", "none"));

TEST(TorchScriptExportPath, SitsBesideThePoseFile) {
  EXPECT_EQ(TorchScriptPathFor("checkpoints/cyclevo.pt"),
            fs::path("checkpoints/cyclevo.torchscript.pt"));
}

}  // namespace
}  // namespace bodyslam::models
