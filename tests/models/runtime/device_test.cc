// runtime.device: one policy for every network (models/runtime/torch_runtime.h). These machines
// have no GPU, so the CUDA path itself is not run; what is tested is the selection: cpu works,
// cuda on a build without CUDA and unknown names are config errors naming runtime.device.
#include <gtest/gtest.h>

#include "bodyslam/core/config.h"
#include "bodyslam/core/error.h"
#include "bodyslam/models/runtime/torch_device.h"
#include "bodyslam/models/runtime/torch_runtime.h"

namespace bodyslam::models {
namespace {

TEST(Device, CpuIsAlwaysAvailable) {
  EXPECT_NO_THROW(CheckDevice(Device::kCpu));
  EXPECT_EQ(ResolveDevice(Device::kCpu), torch::Device(torch::kCPU));
}

TEST(Device, CudaWithoutACudaBuildIsAConfigErrorSayingHowToGetOne) {
  if (CudaAvailable()) {
    EXPECT_EQ(ResolveDevice(Device::kCuda).type(), torch::kCUDA);
    GTEST_SKIP() << "this LibTorch build has CUDA: the error path is not reachable";
  }
  try {
    ResolveDevice(Device::kCuda);
    FAIL() << "no error for cuda on a CPU-only build";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.key(), "runtime.device");
    const std::string what = e.what();
    EXPECT_NE(what.find("CPU-only"), std::string::npos) << what;
    EXPECT_NE(what.find("CMAKE_PREFIX_PATH"), std::string::npos) << what;
  }
}

TEST(Device, AnUnknownNameIsAConfigError) {
  for (const char* name : {"gpu", "CUDA", "", "cuda:0"}) {
    SCOPED_TRACE(name);
    try {
      LoadOptions<RuntimeOptions>(ConfigSource::FromString(Str("device: '", name, "'\n")));
      FAIL() << "accepted";
    } catch (const ConfigError& e) {
      EXPECT_EQ(e.key(), "device");  // runtime.device inside a config's runtime section
    }
  }
  EXPECT_EQ(LoadOptions<RuntimeOptions>(ConfigSource::FromString("device: cuda\n")).device,
            Device::kCuda);
}

}  // namespace
}  // namespace bodyslam::models
