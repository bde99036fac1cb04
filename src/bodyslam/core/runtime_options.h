// Options shared by every command that computes: threads and device (config section `runtime`).
#pragma once

#include "bodyslam/core/log.h"
#include "bodyslam/core/options.h"

namespace bodyslam {

// Where networks run (torch::Device through models::ResolveDevice, torch TUs only).
enum class Device { kCpu, kCuda };
inline constexpr EnumName<Device> kDeviceNames[] = {{"cpu", Device::kCpu}, {"cuda", Device::kCuda}};
inline constexpr EnumName<log::Level> kLogLevelNames[] = {{"debug", log::Level::kDebug},
                                                          {"info", log::Level::kInfo},
                                                          {"warning", log::Level::kWarning},
                                                          {"error", log::Level::kError}};

struct RuntimeOptions {
  int threads = 0;  // Debian's LibTorch starts with 1
  Device device = Device::kCpu;
  log::Level log_level = log::Level::kInfo;

  void Visit(OptionVisitor& v) {
    v.Field("threads", threads, "Intra-op threads for LibTorch and OpenCV; 0 = all cores.");
    v.Enum("device", device, kDeviceNames, "Device for the networks.");
    v.Enum("log_level", log_level, kLogLevelNames, "Console verbosity.");
  }
  void Check() const { CheckOption(threads >= 0, "threads", "must be >= 0 (0 = all cores)"); }
  // Threads to use after resolving 0 to the number of cores.
  int ResolvedThreads() const;
};

// Applies log level and OpenCV threads (torch threads are applied by models::ApplyRuntime).
void ApplyRuntimeBasics(const RuntimeOptions& options);

}  // namespace bodyslam
