// ZoeDepth port against the official reference fixtures (../shared/fixtures/zoe, or the folder in
// BODYSLAM_ZOE_FIXTURES): every fixture set found there (a subfolder with config.json) is built
// from its config, loaded from its official-format checkpoint and run on its inputs; every tensor
// recorded in its index.json must be produced with the same shape and within
//   max|cpp - ref| <= 1e-4 * max|ref|
// (PROVENANCE.md: 50x the 1-vs-2-thread noise of the reference, 5x its float32-vs-float64 error).
#include <torch/torch.h>

#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>

#include "bodyslam/core/error.h"
#include "bodyslam/core/file_util.h"
#include "bodyslam/models/zoe/layers.h"
#include "bodyslam/models/zoe/onednn_matmul.h"
#include "bodyslam/models/zoe/zoe_config.h"
#include "bodyslam/models/zoe/zoe_model.h"
#include "support/test_support.h"
#include "support/zoe_fixtures.h"

namespace bodyslam::zoe {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr double kRelTolerance = 1e-4;

using testing::ReadBin;
using testing::ReadJson;
using testing::ZoeFixtureCheckpoint;
using testing::ZoeFixtureRoot;
using testing::ZoeFixtureSets;

ZoeDepth BuildFromFixture(const fs::path& set) {
  const ZoeConfig config = ZoeConfigFromFixtureJson(set / "config.json");
  ZoeDepth model(config);
  model->LoadCheckpoint(ZoeFixtureCheckpoint(set));
  model->eval();
  return model;
}

TEST(ZoeFixtures, EverySetReproducesEveryRecordedTensor) {
  const auto root = ZoeFixtureRoot();
  if (!root) GTEST_SKIP() << "../shared is absent and BODYSLAM_ZOE_FIXTURES is unset";
  const auto sets = ZoeFixtureSets(*root);
  ASSERT_FALSE(sets.empty()) << "no fixture set (a folder with config.json) in " << *root;
  torch::NoGradGuard no_grad;
  for (const auto& set : sets) {
    const std::string set_name = set.filename().string();
    SCOPED_TRACE(set_name);
    ZoeDepth model = BuildFromFixture(set);
    const json index = ReadJson(set / "index.json");
    for (const auto& [input_name, input_meta] : index.at("inputs").items()) {
      SCOPED_TRACE(input_name);
      const auto x = ReadBin(set / "inputs" / (input_name + ".bin"), input_meta);
      Trace trace;
      const ZoeOutput out = model->Forward(x, &trace);
      std::vector<std::string> domains;
      trace["infer"] = model->Infer(x, /*with_flip_aug=*/true, /*pad_input=*/true, &domains);
      trace["infer_noflip"] =
          model->Infer(x, /*with_flip_aug=*/false, /*pad_input=*/true, &domains);

      const json& run = index.at("run_info").at(input_name);
      if (run.contains("routed_domain")) {
        EXPECT_EQ(out.domain, run.at("routed_domain").get<std::string>());
        EXPECT_EQ(domains, run.at("routed_domain_infer_passes").get<std::vector<std::string>>());
      }
      double worst = 0.0;
      std::string worst_name;
      for (const auto& [name, meta] : index.at("expected").at(input_name).items()) {
        const auto ref = ReadBin(set / "expected" / input_name / (name + ".bin"), meta);
        const auto it = trace.find(name);
        if (it == trace.end()) {
          ADD_FAILURE() << set_name << "/" << input_name << ": the port does not produce '" << name
                        << "'";
          continue;
        }
        const auto got = it->second.to(torch::kCPU);
        if (got.sizes() != ref.sizes()) {
          ADD_FAILURE() << set_name << "/" << input_name << "/" << name << ": shape " << got.sizes()
                        << ", expected " << ref.sizes();
          continue;
        }
        const double max_ref = ref.abs().max().item<double>();
        const double max_err = (got - ref).abs().max().item<double>();
        const double rel = max_err / std::max(max_ref, 1e-30);
        std::printf(
            "[zoe fixture] %-14s %-5s %-24s max_abs_err %.3e  max|ref| %.3e  rel %.3e  %s\n",
            set_name.c_str(), input_name.c_str(), name.c_str(), max_err, max_ref, rel,
            rel <= kRelTolerance ? "ok" : "FAIL");
        EXPECT_LE(rel, kRelTolerance) << set_name << "/" << input_name << "/" << name;
        if (rel > worst) {
          worst = rel;
          worst_name = name;
        }
      }
      std::printf("[zoe fixture] %s/%s: worst relative error %.3e (%s)\n", set_name.c_str(),
                  input_name.c_str(), worst, worst_name.c_str());
    }
  }
}

// The official AttractorLayer(s) call inv_attractor(dx) without alpha, so the configured
// `attractor_alpha: 1000` is not what runs; the function default 300 is. Shows that the fixtures
// tell the two apart (so the port's choice is tested, not assumed).
TEST(ZoeFixtures, AttractorsUseTheFunctionDefaultAlphaNotTheConfiguredOne) {
  const auto root = ZoeFixtureRoot();
  for (const char* name : {"tiny_ZoeD_N", "tiny_ZoeD_K"}) {
    if (!root || !fs::exists(*root / name / "config.json"))
      GTEST_SKIP() << "no " << name << " fixture";
    SCOPED_TRACE(name);
    torch::NoGradGuard no_grad;
    ZoeDepth model = BuildFromFixture(*root / name);
    const json index = ReadJson(*root / name / "index.json");
    const auto x = ReadBin(*root / name / "inputs/endo.bin", index.at("inputs").at("endo"));
    const auto& meta = index.at("expected").at("endo").at("attractor_3_centers");
    const auto ref = ReadBin(*root / name / "expected/endo/attractor_3_centers.bin", meta);
    auto rel_error = [&] {
      Trace trace;
      model->Forward(x, &trace);
      return (trace.at("attractor_3_centers") - ref).abs().max().item<double>() /
             ref.abs().max().item<double>();
    };
    const double with_default = rel_error();
    int changed = 0;
    for (const auto& m : model->modules()) {
      if (auto* a = dynamic_cast<Attractor*>(m.get())) {
        a->alpha = 1000.0;
        ++changed;
      }
    }
    EXPECT_EQ(changed, 4);
    const double with_configured = rel_error();
    std::printf("[zoe fixture] %s attractor_3_centers rel error: alpha 300 %.3e, alpha 1000 %.3e\n",
                name, with_default, with_configured);
    EXPECT_LE(with_default, kRelTolerance);
    EXPECT_GT(with_configured, kRelTolerance);
  }
}

TEST(ZoeFixtures, ResizeRuleMatchesTheOfficialGetSize) {
  const auto root = ZoeFixtureRoot();
  if (!root || !fs::exists(*root / "resize_cases.json")) GTEST_SKIP() << "no resize_cases.json";
  const json cases = ReadJson(*root / "resize_cases.json");
  int checked = 0;
  for (const auto& c : cases.at("resize")) {
    PrepConfig prep;
    prep.net_hw = {c.at("net_hw")[0].get<int>(), c.at("net_hw")[1].get<int>()};
    prep.keep_aspect_ratio = c.at("keep_aspect_ratio").get<bool>();
    const int h = c.at("input_hw")[0].get<int>(), w = c.at("input_hw")[1].get<int>();
    const auto got = ResizeSize(prep, h, w);
    EXPECT_EQ(got[0], c.at("output_hw")[0].get<int>()) << h << "x" << w;
    EXPECT_EQ(got[1], c.at("output_hw")[1].get<int>()) << h << "x" << w;
    ++checked;
  }
  EXPECT_GT(checked, 0);
  int padded = 0;
  for (const auto& c : cases.at("infer_padding")) {
    const int h = c.at("input_hw")[0].get<int>(), w = c.at("input_hw")[1].get<int>();
    const auto pad = InferPadding(InferConfig{}, h, w);
    EXPECT_EQ(pad[0], c.at("pad_h").get<int>()) << h << "x" << w;
    EXPECT_EQ(pad[1], c.at("pad_w").get<int>()) << h << "x" << w;
    ++padded;
  }
  EXPECT_GT(padded, 0);
}

// A batch gives each image what it gets alone (ZoeD_N/K; ZoeD_NK routes a batch as one).
TEST(ZoeFixtures, BatchedInferenceMatchesSingleImages) {
  const auto root = ZoeFixtureRoot();
  if (!root || !fs::exists(*root / "tiny_ZoeD_K/config.json"))
    GTEST_SKIP() << "no tiny_ZoeD_K fixture";
  torch::NoGradGuard no_grad;
  ZoeDepth model = BuildFromFixture(*root / "tiny_ZoeD_K");
  const json index = ReadJson(*root / "tiny_ZoeD_K/index.json");
  const auto x = ReadBin(*root / "tiny_ZoeD_K/inputs/endo.bin", index.at("inputs").at("endo"));
  const auto x2 = torch::flip(x, {2}).contiguous() * 0.8;
  const auto single_a = model->Infer(x);
  const auto single_b = model->Infer(x2);
  const auto batch = model->Infer(torch::cat({x, x2}));
  ASSERT_EQ(batch.sizes(), (std::vector<int64_t>{2, 1, x.size(2), x.size(3)}));
  const double scale = single_a.abs().max().item<double>();
  EXPECT_LE((batch[0] - single_a[0]).abs().max().item<double>(), 1e-5 * scale);
  EXPECT_LE((batch[1] - single_b[0]).abs().max().item<double>(), 1e-5 * scale);
  EXPECT_GT((single_a - single_b).abs().max().item<double>(), 1e-2 * scale);  // the inputs differ
}

TEST(ZoeFixtures, FullSizeManifestsAreExactlyWhatTheModulesExpect) {
  const auto root = ZoeFixtureRoot();
  if (!root || !fs::exists(*root / "manifest_ZoeD_N.txt")) GTEST_SKIP() << "no full-size manifests";
  for (const Variant v : {Variant::kN, Variant::kK, Variant::kNK}) {
    const std::string name = VariantName(v);
    SCOPED_TRACE(name);
    // Parameters are allocated, never touched: building a full-size model costs no memory here.
    ZoeDepth model(ZoeConfig::Official(v));
    std::map<std::string, std::vector<int64_t>> expected;
    for (const auto& [key, shape] : model->ExpectedKeys()) expected[key] = shape;
    std::map<std::string, std::string> dtypes;  // manifest spelling: float32 / int64
    auto dtype_name = [](const torch::Tensor& t) {
      return t.scalar_type() == torch::kFloat  ? std::string("float32")
             : t.scalar_type() == torch::kLong ? std::string("int64")
                                               : std::string(c10::toString(t.scalar_type()));
    };
    for (const auto& item : model->named_parameters(true))
      dtypes[item.key()] = dtype_name(item.value());
    for (const auto& item : model->named_buffers(true))
      dtypes[item.key()] = dtype_name(item.value());
    std::ifstream in(*root / ("manifest_" + name + ".txt"));
    std::string line;
    size_t ignored = 0, matched = 0;
    while (std::getline(in, line)) {
      if (line.empty()) continue;
      const auto tab1 = line.find('\t'), tab2 = line.rfind('\t');
      const std::string key = line.substr(0, tab1);
      std::string shape_text = line.substr(tab1 + 2, tab2 - tab1 - 3);
      std::vector<int64_t> shape;
      std::stringstream ss(shape_text);
      for (std::string d; std::getline(ss, d, ',');) shape.push_back(std::stoll(d));
      const auto it = expected.find(key);
      if (it == expected.end()) {
        EXPECT_TRUE(IsIgnoredKey(key)) << "manifest key the modules do not expect: " << key;
        ++ignored;
        continue;
      }
      EXPECT_EQ(it->second, shape) << key;
      EXPECT_EQ(dtypes.at(key), line.substr(tab2 + 1)) << key;
      expected.erase(it);
      ++matched;
    }
    for (const auto& [key, shape] : expected)
      ADD_FAILURE() << "module expects a key the manifest lacks: " << key;
    // 24 relative_position_index buffers + fc_norm.{weight,bias} + head.{weight,bias}.
    EXPECT_EQ(ignored, 28u);
    EXPECT_GT(matched, 500u);
  }
}

TEST(ZoeLoading, WrongCheckpointsAreRejectedWithTheKeysListed) {
  const auto root = ZoeFixtureRoot();
  if (!root || !fs::exists(*root / "tiny_ZoeD_N/config.json"))
    GTEST_SKIP() << "no tiny_ZoeD_N fixture";
  const fs::path n_set = *root / "tiny_ZoeD_N";
  ZoeDepth model(ZoeConfigFromFixtureJson(n_set / "config.json"));
  auto state = checkpoint::ReadStateDict(n_set / "tiny_ZoeD_N.pt");
  auto expect_error = [&](const checkpoint::NamedTensors& s, const std::string& what) {
    try {
      model->LoadStateDict(s, "test.pt");
      ADD_FAILURE() << "accepted a bad state dict (" << what << ")";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("test.pt"), std::string::npos) << e.what();
    }
  };
  {  // a missing key
    auto s = state;
    s.erase(s.begin() + 5);
    expect_error(s, "1 missing:\n    " + state[5].first);
  }
  {  // an unknown key
    auto s = state;
    s.emplace_back("extra.weight", torch::zeros({2}));
    expect_error(s, "1 unexpected:\n    extra.weight");
  }
  {  // a wrong shape
    auto s = state;
    s[1].second = torch::zeros({3});
    expect_error(s, "1 with the wrong shape or dtype:\n    " + state[1].first);
  }
  // The K checkpoint does not fit the N model (normed attractors have twice the outputs, other
  // sizes).
  if (fs::exists(*root / "tiny_ZoeD_K/tiny_ZoeD_K.pt")) {
    expect_error(checkpoint::ReadStateDict(*root / "tiny_ZoeD_K/tiny_ZoeD_K.pt"), "wrong shape");
  }
  // The correct one loads.
  EXPECT_NO_THROW(model->LoadStateDict(state, "test.pt"));
}

// The oneDNN token GEMMs (BeitConfig::onednn_gemm, the default) compute what torch::linear /
// torch::matmul compute: every recorded stage of a fixture input agrees between the two kernel
// choices far inside the fixture tolerance (both are also checked against the references above).
TEST(ZoeKernels, OneDnnGemmsMatchThePlainOps) {
  const auto root = ZoeFixtureRoot();
  if (!root || !fs::exists(*root / "tiny_ZoeD_N/config.json"))
    GTEST_SKIP() << "no tiny_ZoeD_N fixture";
  const fs::path set = *root / "tiny_ZoeD_N";
  torch::NoGradGuard no_grad;
  ZoeConfig config = ZoeConfigFromFixtureJson(set / "config.json");
  ASSERT_TRUE(config.beit.onednn_gemm);
  ZoeDepth fast = BuildFromFixture(set);
  config.beit.onednn_gemm = false;
  ZoeDepth plain(config);
  plain->LoadCheckpoint(set / "tiny_ZoeD_N.pt");
  plain->eval();
  const json index = ReadJson(set / "index.json");
  const auto x = ReadBin(set / "inputs/rand.bin", index.at("inputs").at("rand"));
  Trace a, b;
  fast->Forward(torch::cat({x, x.flip({3})}), &a);  // a batch of two
  plain->Forward(torch::cat({x, x.flip({3})}), &b);
  for (const auto& [name, t] : b) {
    const double scale = t.abs().max().item<double>();
    EXPECT_LE((a.at(name) - t).abs().max().item<double>(), 1e-5 * scale + 1e-7) << name;
  }
  // And a linear at BEiT-L's size (the tiny model's GEMMs are small).
  torch::manual_seed(11);
  const auto tokens = torch::randn({2, 97, 1024});
  const auto w = torch::randn({1536, 1024}) / 32;
  const auto bias = torch::randn({1536});
  const auto ref = torch::linear(tokens, w, bias);
  const auto got = OneDnnLinear(tokens, w, bias);
  ASSERT_EQ(got.sizes(), ref.sizes());
  EXPECT_LE((got - ref).abs().max().item<double>(), 1e-5 * ref.abs().max().item<double>());
}

// OneDnnMatmul against torch's float ops: every epilogue step, strided operands (the fast path's
// views of the fused qkv output), a strided output, and bfloat16 operands.
TEST(ZoeKernels, OneDnnMatmulMatchesTorchWithEveryEpilogue) {
  if (!OneDnnAvailable()) GTEST_SKIP() << "LibTorch without oneDNN";
  torch::manual_seed(5);
  torch::NoGradGuard no_grad;
  const int64_t n = 37, k = 24, o = 40;
  const auto a = torch::randn({n, k});
  const auto w = torch::randn({o, k}) / 5;  // (out, in) as a Linear's weight
  const auto bias = torch::randn({o});
  const auto scale = torch::rand({o}) + 0.5;
  const auto add = torch::randn({n, o});
  MatmulEpilogue e;
  e.bias = bias;
  e.gelu = true;
  e.column_scale = scale;
  e.add = add;
  auto out = torch::empty({n, o});
  OneDnnMatmul(a, w.t(), out, e);
  const auto ref = torch::gelu(torch::linear(a, w, bias)) * scale + add;
  EXPECT_LE((out - ref).abs().max().item<double>(), 1e-5 * ref.abs().max().item<double>());

  // Batched, strided: q (h, n, d) and k^T (h, d, n) read out of one (n, 3, h, d) tensor, alpha
  // and a full-size add (the attention bias), written into heads of an (n, h, d) output.
  const int64_t h = 3, d = 8;
  const auto qkv = torch::randn({n, 3, h, d});
  const auto q = qkv.select(1, 0).permute({1, 0, 2});
  const auto kt = qkv.select(1, 1).permute({1, 2, 0});
  const auto v = qkv.select(1, 2).permute({1, 0, 2});
  const auto attn_bias = torch::randn({h, n, n});
  MatmulEpilogue logit_epi;
  logit_epi.alpha = 0.3;
  logit_epi.add = attn_bias;
  auto logits = torch::empty({h, n, n});
  OneDnnMatmul(q, kt, logits, logit_epi);
  const auto logits_ref = torch::matmul(q * 0.3, kt) + attn_bias;
  EXPECT_LE((logits - logits_ref).abs().max().item<double>(),
            1e-5 * logits_ref.abs().max().item<double>());
  const auto probs = torch::softmax(logits_ref, -1);
  auto heads = torch::zeros({n, h, d});
  OneDnnMatmul(probs, v, heads.permute({1, 0, 2}));
  const auto heads_ref = torch::matmul(probs, v).permute({1, 0, 2});
  EXPECT_LE((heads - heads_ref).abs().max().item<double>(),
            1e-5 * heads_ref.abs().max().item<double>());

  // bfloat16 operands, float accumulation: the error is the operands' rounding (2^-9 relative
  // each), far below what a wrong layout would give.
  if (CpuHasAvx512Bf16()) {
    auto out16 = torch::empty({n, o});
    OneDnnMatmul(a.to(torch::kBFloat16), w.to(torch::kBFloat16).t(), out16, e);
    const double err = (out16 - ref).abs().max().item<double>();
    EXPECT_LE(err, 2e-2 * ref.abs().max().item<double>());
    EXPECT_GT(err, 0.0);  // it really ran in bfloat16
  }
}

// depth.zoe.precision: bf16 against fp32 on the tiny ZoeD_N fixture (its official-format weights
// and both recorded inputs), for model(x) and infer(x). bfloat16 keeps 8 significant bits, so
// every GEMM / convolution operand is rounded by up to 2^-9 = 0.2 %, and the rounding goes
// through 24 blocks, the decoder and the metric head. Measured here (2026-12-18, AMD EPYC with
// AVX512-BF16; the test prints them): metric depth max / mean relative difference 1.3-2.5e-2 /
// 1.2-2.5e-3 over both inputs, forward and infer (first build: 2.49e-2 / 1.73e-3 endo forward;
// with oneDNN's softmax: 1.66e-2 / 2.11e-3). Bounds: 4 % for the worst pixel and 0.5 % on
// average (~1.6x and 2x the largest measured). What they catch: a broken bf16 kernel, e.g.
// LibTorch 1.13's bf16 conv_transpose2d (a 1x1 output: hence float there) gave 36 % / 14 %.
// They do not replace the fp32 fixture tests: plausible porting mistakes move the metric depth
// by 2-13 % at the worst pixel (PROVENANCE.md, sensitivity_tiny_ZoeD_N.json), the range the bf16
// rounding itself reaches. The switch back to fp32 must be exact.
TEST(ZoeKernels, Bf16StaysCloseToFp32) {
  const auto root = ZoeFixtureRoot();
  if (!root) GTEST_SKIP() << "../shared is absent and BODYSLAM_ZOE_FIXTURES is unset";
  if (!fs::exists(*root / "tiny_ZoeD_N/config.json")) GTEST_SKIP() << "no tiny_ZoeD_N fixture";
  if (!ZoeDepthImpl::Bf16Supported())
    GTEST_SKIP() << "this CPU has no AVX512-BF16 (or LibTorch has no oneDNN): bf16 cannot run";
  const fs::path set = *root / "tiny_ZoeD_N";
  torch::NoGradGuard no_grad;
  ZoeDepth model = BuildFromFixture(set);
  const json index = ReadJson(set / "index.json");
  for (const char* input : {"endo", "rand"}) {
    SCOPED_TRACE(input);
    const auto x =
        ReadBin(set / "inputs" / (std::string(input) + ".bin"), index.at("inputs").at(input));
    model->SetPrecision(Precision::kFp32);
    const auto fp32 = model->Forward(x).metric_depth;
    const auto fp32_infer = model->Infer(x);
    model->SetPrecision(Precision::kBf16);
    ASSERT_EQ(model->precision(), Precision::kBf16);
    const auto bf16 = model->Forward(x).metric_depth;
    const auto bf16_infer = model->Infer(x);
    ASSERT_EQ(bf16.scalar_type(), torch::kFloat);
    auto compare = [&](const char* name, const torch::Tensor& ref, const torch::Tensor& got) {
      ASSERT_EQ(got.sizes(), ref.sizes()) << name;
      const auto rel = (got - ref).abs() / ref.abs();
      const double max_rel = rel.max().item<double>(), mean_rel = rel.mean().item<double>();
      std::printf("[zoe bf16] %s %-7s metric depth vs fp32: max rel %.3e, mean rel %.3e\n", input,
                  name, max_rel, mean_rel);
      EXPECT_LE(max_rel, 4e-2) << name;
      EXPECT_LE(mean_rel, 5e-3) << name;
      EXPECT_GT(max_rel, 0.0) << name << ": bf16 gave fp32's result bit for bit (did not run)";
    };
    compare("forward", fp32, bf16);
    compare("infer", fp32_infer, bf16_infer);
    model->SetPrecision(Precision::kFp32);
    EXPECT_TRUE(torch::equal(model->Forward(x).metric_depth, fp32));
  }
}

// The variant follows from the keys of every fixture checkpoint, and a state dict of another
// network is refused by name.
TEST(ZoeLoading, VariantIsDetectedFromTheCheckpointKeys) {
  const auto root = ZoeFixtureRoot();
  if (!root) GTEST_SKIP() << "../shared is absent and BODYSLAM_ZOE_FIXTURES is unset";
  const auto sets = ZoeFixtureSets(*root);
  ASSERT_FALSE(sets.empty());
  for (const auto& set : sets) {
    SCOPED_TRACE(set.filename().string());
    const json config = ReadJson(set / "config.json");
    const auto state =
        checkpoint::ReadStateDict(set / config.at("checkpoint").at("file").get<std::string>());
    EXPECT_EQ(VariantName(DetectVariant(state, "x.pt")), config.at("variant").get<std::string>());
  }
  checkpoint::NamedTensors other = {{"encoder.conv1.weight", torch::zeros({4, 3, 3, 3})}};
  try {
    DetectVariant(other, "other.pt");
    ADD_FAILURE() << "accepted a foreign state dict";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("other.pt: not a ZoeDepth state dict"), std::string::npos)
        << e.what();
  }
}

// kB of a /proc/self/status field (VmRSS, VmHWM).
int64_t ProcStatusKb(const std::string& field) {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(field + ":", 0) == 0) return std::stoll(line.substr(field.size() + 1));
  }
  return -1;
}

// Loading must not hold two copies of the weights: the tensors read from the file become the
// parameters. Needs a full-size checkpoint, named by BODYSLAM_ZOE_FULL_CHECKPOINT (ZoeD_M12_N.pt,
// or a random one: `/usr/bin/python3 bench/zoe_peer.py --save-random-checkpoint /tmp/n.pt
// --manifest ../shared/fixtures/zoe/manifest_ZoeD_N.txt`); skipped without one.
TEST(ZoeLoading, FullSizeCheckpointLoadsWithOneCopyOfTheWeights) {
  const char* env = std::getenv("BODYSLAM_ZOE_FULL_CHECKPOINT");
  if (!env || !*env) GTEST_SKIP() << "BODYSLAM_ZOE_FULL_CHECKPOINT is unset";
  const fs::path pt(env);
  ASSERT_TRUE(fs::exists(pt)) << pt;
  const double file_mb = static_cast<double>(fs::file_size(pt)) / (1 << 20);
  const int64_t rss_before = ProcStatusKb("VmRSS");
  ZoeDepth model(ZoeConfig::Official(Variant::kN));
  model->LoadCheckpoint(pt);
  const double peak_mb = static_cast<double>(ProcStatusKb("VmHWM") - rss_before) / 1024;
  const double rss_mb = static_cast<double>(ProcStatusKb("VmRSS") - rss_before) / 1024;
  std::printf(
      "[zoe load] %s: file %.0f MB, peak RSS growth while loading %.0f MB (%.2fx), "
      "resident after %.0f MB\n",
      pt.string().c_str(), file_mb, peak_mb, peak_mb / file_mb, rss_mb);
  // One copy of the weights plus the unused relative_position_index buffers (64 MB) and slack.
  EXPECT_LT(peak_mb, 1.25 * file_mb);
  torch::NoGradGuard no_grad;
  const auto state = checkpoint::ReadStateDict(pt);  // the values arrived
  std::map<std::string, torch::Tensor> params;
  for (const auto& item : model->named_parameters(true)) params[item.key()] = item.value();
  size_t compared = 0;
  for (const auto& [key, t] : state) {
    if (!params.count(key)) continue;
    EXPECT_TRUE(torch::equal(params.at(key), t)) << key;
    ++compared;
  }
  EXPECT_EQ(compared, params.size());
}

}  // namespace
}  // namespace bodyslam::zoe
