// The inference path of PoseEstimator (pose_inference.h) computes what the modules compute:
// the padded input, the fused instance norm + ReLU, the whole forward for each norm, and the
// poses PoseEstimator returns (chunked batches included).
#include "bodyslam/models/posenet/pose_inference.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <optional>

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

cyclevo::NetworkOptions SmallNetwork(const std::string& norm, int crop = 48) {
  cyclevo::NetworkOptions o;
  o.crop = crop;
  o.encoder_widths = {16, 32, 48};
  o.pose_conv_width = 40;
  o.pose_hidden = 24;
  o.norm = ValueOf(norm, cyclevo::kNormNames, "norm");
  return o;
}

// Random weights large enough that every layer matters (and random batch-norm statistics).
void Randomize(Net& net) {
  torch::NoGradGuard no_grad;
  for (auto& p : net.parameters()) p.copy_(torch::randn_like(p) * 0.2);
  for (auto& b : net.named_buffers()) {
    if (b.key().find("running_var") != std::string::npos) b.value().uniform_(0.5, 2.0);
    if (b.key().find("running_mean") != std::string::npos) b.value().uniform_(-0.2, 0.2);
  }
}

std::vector<uint8_t> RandomBytes(size_t n) {
  const torch::Tensor r = torch::randint(0, 256, {static_cast<int64_t>(n)}, torch::kUInt8);
  return std::vector<uint8_t>(r.data_ptr<uint8_t>(), r.data_ptr<uint8_t>() + n);
}

double MaxAbs(const torch::Tensor& a) { return a.abs().max().item<double>(); }

TEST(PoseInference, PaddedPairInputIsTheModulesInput) {
  torch::manual_seed(1);
  const int n = 3, crop = 20, pad = 3;
  const auto prev = RandomBytes(static_cast<size_t>(n) * crop * crop * 3);
  const auto cur = RandomBytes(prev.size());
  const torch::Tensor expected =
      torch::reflection_pad2d(torch::cat({CropsToTensor(prev.data(), n, crop, crop, torch::kCPU),
                                          CropsToTensor(cur.data(), n, crop, crop, torch::kCPU)},
                                         1),
                              {pad, pad, pad, pad});
  const torch::Tensor got = PaddedPairInput(prev.data(), cur.data(), n, crop, pad);
  ASSERT_EQ(got.sizes(), expected.sizes());
  EXPECT_TRUE(got.is_contiguous(torch::MemoryFormat::ChannelsLast));
  EXPECT_TRUE(torch::equal(got, expected));
}

TEST(PoseInference, InstanceNormReluMatchesInstanceNormThenRelu) {
  torch::manual_seed(2);
  // A large offset and a small spread per channel: the variance must not cancel.
  const torch::Tensor x =
      torch::randn({2, 24, 33, 17}) * 0.05 + torch::linspace(-40, 60, 24).view({1, 24, 1, 1});
  const torch::Tensor expected = torch::relu(
      torch::instance_norm(x, {}, {}, {}, {}, /*use_input_stats=*/true, 0.1, 1e-5, false));
  torch::Tensor y = x.contiguous(torch::MemoryFormat::ChannelsLast);
  InstanceNormReluInPlace(y, 1e-5);
  EXPECT_LT(MaxAbs(y - expected), 2e-4);
  EXPECT_GT(MaxAbs(expected), 1.0);  // the comparison is not between zeros
  // Wrong layouts are refused rather than misread.
  torch::Tensor nchw = x.clone();
  EXPECT_ANY_THROW(InstanceNormReluInPlace(nchw, 1e-5));
}

class PoseInferenceNorm : public ::testing::TestWithParam<std::string> {};

// The fast path's poses for three random pairs against the modules' forward.
void ExpectFastPathMatchesTheModules(const cyclevo::NetworkOptions& o) {
  Net net(o);
  Randomize(net);
  net.eval();
  const torch::Tensor pair = torch::rand({3, 6, o.crop, o.crop}) * 2 - 1;
  torch::NoGradGuard no_grad;
  const torch::Tensor expected = net.pose_tail->forward(net.encoder->forward(pair)).M;
  const FastPoseNet fast(*net.encoder, *net.pose_tail, o.crop, Precision::kFp32);
  const torch::Tensor got = fast.ForwardPair(pair);
  ASSERT_EQ(got.sizes(), expected.sizes());
  EXPECT_LT(MaxAbs(got - expected), 1e-4) << got[0] << expected[0];
  // The poses differ between pairs (a network that ignored its input would pass the above).
  EXPECT_GT(MaxAbs(expected[0] - expected[1]), 1e-3);
}

TEST_P(PoseInferenceNorm, ForwardMatchesTheModules) {
  torch::manual_seed(3);
  ExpectFastPathMatchesTheModules(SmallNetwork(GetParam()));
}

INSTANTIATE_TEST_SUITE_P(Norms, PoseInferenceNorm, ::testing::Values("instance", "batch", "none"));

TEST(PoseInference, ForwardMatchesTheModulesWithTheMomentsPool) {
  torch::manual_seed(5);
  cyclevo::NetworkOptions o = SmallNetwork("instance");
  o.pose_pool = cyclevo::PosePool::kMoments;
  ExpectFastPathMatchesTheModules(o);
  // `flatten` still runs the modules' forward.
  o.pose_pool = cyclevo::PosePool::kFlatten;
  Net flat(o);
  EXPECT_THROW(FastPoseNet(*flat.encoder, *flat.pose_tail, o.crop, Precision::kFp32), Error);
}

// model.flow_input: the fast path computes the pair's flow as the modules do, on float pairs and
// on the uint8 crops of the inference loop.
TEST(PoseInference, ForwardMatchesTheModulesWithTheFlowInput) {
  torch::manual_seed(6);
  cyclevo::NetworkOptions o = SmallNetwork("instance");
  o.pose_pool = cyclevo::PosePool::kMoments;
  o.flow_input = true;
  ExpectFastPathMatchesTheModules(o);
  Net net(o);
  Randomize(net);
  net.eval();
  // Smooth crops (random values at 1/8 size, upsampled) so the flow is not noise.
  const torch::Tensor smooth = torch::nn::functional::interpolate(
      torch::rand({2, 3, o.crop / 8, o.crop / 8}), torch::nn::functional::InterpolateFuncOptions()
                                                       .size(std::vector<int64_t>{o.crop, o.crop})
                                                       .mode(torch::kBilinear)
                                                       .align_corners(false));
  const torch::Tensor bytes =
      (smooth * 255).round().clamp(0, 255).to(torch::kUInt8).permute({0, 2, 3, 1}).contiguous();
  const torch::Tensor frames = bytes.permute({0, 3, 1, 2}).to(torch::kFloat32) / 127.5 - 1;
  torch::NoGradGuard no_grad;
  const torch::Tensor pair = torch::cat({frames[0].unsqueeze(0), frames[1].unsqueeze(0)}, 1);
  const torch::Tensor expected = net.pose_tail->forward(net.encoder->forward(pair)).M;
  const FastPoseNet fast(*net.encoder, *net.pose_tail, o.crop, Precision::kFp32);
  const torch::Tensor got =
      fast.Forward(bytes[0].data_ptr<uint8_t>(), bytes[1].data_ptr<uint8_t>(), 1, o.crop);
  EXPECT_LT(MaxAbs(got - expected), 1e-4) << got[0] << expected[0];
  // model.image_input: false: the encoder reads the flow alone.
  o.image_input = false;
  ExpectFastPathMatchesTheModules(o);
}

fs::path MakePoseFile(const fs::path& dir, const cyclevo::NetworkOptions& o) {
  Net net(o);
  Randomize(net);
  torch::serialize::OutputArchive archive;
  archive.write("format", c10::IValue(std::string(kPoseFileFormat)));
  archive.write("version", c10::IValue(kPoseFileVersion));
  archive.write("network", c10::IValue(ToYaml(NetworkDoc{o}, false)));
  archive.write("crop", c10::IValue(static_cast<int64_t>(o.crop)));
  archive.write("resize_shorter", c10::IValue(int64_t{0}));
  SaveModuleState(archive, "", net);
  const fs::path file = dir / "pose.pt";
  SaveArchiveAtomic(archive, file);
  return file;
}

double PoseDistance(const geometry::Pose3& a, const geometry::Pose3& b) {
  return (a.matrix() - b.matrix()).cwiseAbs().maxCoeff();
}

TEST(PoseInference, EstimatorDefaultPathMatchesTheModulePathInChunks) {
  torch::manual_seed(4);
  const cyclevo::NetworkOptions o = SmallNetwork("instance", 40);
  const fs::path file = MakePoseFile(bodyslam::testing::TempDir(), o);
  PoseInferenceOptions chunked;
  chunked.max_chunk = 2;  // 5 pairs -> forwards of 2, 2, 1
  PoseEstimator fast = PoseEstimator::Load(file, Device::kCpu, chunked);
  PoseInferenceOptions reference;
  reference.module_forward = true;
  PoseEstimator module = PoseEstimator::Load(file, Device::kCpu, reference);
  EXPECT_EQ(fast.path(), "fast fp32");
  EXPECT_EQ(module.path(), "module");
  const int n = 5;
  const auto prev = RandomBytes(static_cast<size_t>(n) * o.crop * o.crop * 3);
  const auto cur = RandomBytes(prev.size());
  const auto got = fast.EstimateCropped(prev.data(), cur.data(), n);
  const auto expected = module.EstimateCropped(prev.data(), cur.data(), n);
  ASSERT_EQ(got.size(), expected.size());
  for (int i = 0; i < n; ++i) EXPECT_LT(PoseDistance(got[i], expected[i]), 1e-5) << i;
  EXPECT_GT(PoseDistance(expected[0], expected[1]), 1e-4);
  // One pair at a time gives the same poses as the batch.
  const size_t bytes = static_cast<size_t>(o.crop) * o.crop * 3;
  const auto single = fast.EstimateCropped(prev.data() + 4 * bytes, cur.data() + 4 * bytes, 1);
  EXPECT_LT(PoseDistance(single[0], got[4]), 1e-5);
}

TEST(PoseInference, TranslationsComeInTheNetworksUnit) {
  // The same weights recorded with translation_unit_m 0.01 (a view-synthesis network that
  // predicts centimetres): the estimator returns metres, 0.01 x the unit-1 translation, on both
  // paths; the rotation is unchanged.
  cyclevo::NetworkOptions o = SmallNetwork("instance", 32);
  const fs::path dir = bodyslam::testing::TempDir();
  fs::create_directories(dir / "one");
  fs::create_directories(dir / "centi");
  torch::manual_seed(5);
  const fs::path one = MakePoseFile(dir / "one", o);
  o.translation_unit_m = 0.01;
  torch::manual_seed(5);
  const fs::path centi = MakePoseFile(dir / "centi", o);
  const auto prev = RandomBytes(static_cast<size_t>(2) * o.crop * o.crop * 3);
  const auto cur = RandomBytes(prev.size());
  for (bool module_forward : {false, true}) {
    PoseInferenceOptions inference;
    inference.module_forward = module_forward;
    PoseEstimator a = PoseEstimator::Load(one, Device::kCpu, inference);
    PoseEstimator b = PoseEstimator::Load(centi, Device::kCpu, inference);
    const auto pa = a.EstimateCropped(prev.data(), cur.data(), 2);
    const auto pb = b.EstimateCropped(prev.data(), cur.data(), 2);
    for (int i = 0; i < 2; ++i) {
      ASSERT_GT(pa[i].translation().norm(), 1e-6);
      EXPECT_LT((pb[i].translation() - 0.01 * pa[i].translation()).norm(),
                1e-6 * pa[i].translation().norm());
      EXPECT_LT((pb[i].linear() - pa[i].linear()).cwiseAbs().maxCoeff(), 1e-12);
    }
  }
}

TEST(PoseInference, Bf16IsCloseToFp32) {
  torch::manual_seed(5);
  const cyclevo::NetworkOptions o = SmallNetwork("instance", 40);
  const fs::path file = MakePoseFile(bodyslam::testing::TempDir(), o);
  PoseInferenceOptions bf16;
  bf16.precision = Precision::kBf16;
  std::optional<PoseEstimator> low;
  const auto prev = RandomBytes(static_cast<size_t>(2) * o.crop * o.crop * 3);
  const auto cur = RandomBytes(prev.size());
  std::vector<geometry::Pose3> got;
  try {
    low = PoseEstimator::Load(file, Device::kCpu, bf16);
    got = low->EstimateCropped(prev.data(), cur.data(), 2);
  } catch (const std::exception& e) {
    GTEST_SKIP() << "no bfloat16 convolutions on this CPU: " << e.what();
  }
  EXPECT_EQ(low->path(), "fast bf16");
  PoseEstimator fp32 = PoseEstimator::Load(file, Device::kCpu);
  const auto expected = fp32.EstimateCropped(prev.data(), cur.data(), 2);
  for (int i = 0; i < 2; ++i) {
    const double d = PoseDistance(got[i], expected[i]);
    EXPECT_LT(d, 0.05) << i;  // bf16 keeps 8 mantissa bits
    EXPECT_GT(d, 1e-7) << i;  // and the convolutions really ran in bf16
  }
}

}  // namespace
}  // namespace bodyslam::models
