#include "bodyslam/core/runtime_options.h"

#include <opencv2/core.hpp>
#include <thread>

#include "bodyslam/core/log.h"

namespace bodyslam {

int RuntimeOptions::ResolvedThreads() const {
  if (threads > 0) return threads;
  const unsigned n = std::thread::hardware_concurrency();
  return n > 0 ? static_cast<int>(n) : 1;
}

void ApplyRuntimeBasics(const RuntimeOptions& options) {
  log::SetLevel(options.log_level);
  cv::setNumThreads(options.ResolvedThreads());
}

}  // namespace bodyslam
