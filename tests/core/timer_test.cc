#include "bodyslam/core/timer.h"

#include <chrono>
#include <cstdlib>
#include <string>
#include <thread>

#include "support/test_support.h"

namespace bodyslam {
namespace {

// The rate in a progress line `label [...] done/total R it/s ETA mm:ss ...`.
double PrintedRate(const std::string& line) {
  const size_t end = line.rfind(" it/s");
  const size_t begin = line.rfind(' ', end - 1);
  return std::atof(line.substr(begin + 1, end - begin - 1).c_str());
}

// A resumed training run starts its bar at the step it resumed from: the rate counts the steps of
// this run only (20 steps in >= 0.2 s: at most 100 it/s), not the 1,000 done before it.
TEST(ProgressBar, ARateCountsOnlyTheStepsSinceItsStart) {
  ::testing::internal::CaptureStderr();
  {
    ProgressBar bar("train", 4000, /*start=*/1000);
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    bar.Update(1020);
  }
  const std::string line = ::testing::internal::GetCapturedStderr();
  ASSERT_NE(line.find("1020/4000"), std::string::npos) << line;
  EXPECT_GT(PrintedRate(line), 0.0) << line;
  EXPECT_LE(PrintedRate(line), 100.0) << line;
}

}  // namespace
}  // namespace bodyslam
