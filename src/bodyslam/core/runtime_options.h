// Options shared by every command that computes: threads and device (config section `runtime`).
#pragma once

#include <string>

#include "bodyslam/core/options.h"

namespace bodyslam {

struct RuntimeOptions {
  // Intra-op threads for LibTorch and OpenCV; 0 = all cores. (Debian's LibTorch starts with 1.)
  int threads = 0;
  // Where networks run.
  std::string device = "cpu";
  // Console verbosity.
  std::string log_level = "info";

  void Visit(OptionVisitor& v) {
    v.Field("threads", threads, "Intra-op threads for LibTorch and OpenCV; 0 = all cores.");
    v.Choice("device", device, {"cpu", "cuda"}, "Device for the networks.");
    v.Choice("log_level", log_level, {"debug", "info", "warning", "error"}, "Console verbosity.");
  }
  void Check() const { CheckOption(threads >= 0, "threads", "must be >= 0 (0 = all cores)"); }
  // Threads to use after resolving 0 to the number of cores.
  int ResolvedThreads() const;
};

// Applies log level and OpenCV threads (torch threads are applied by models::ApplyRuntime).
void ApplyRuntimeBasics(const RuntimeOptions& options);

}  // namespace bodyslam
