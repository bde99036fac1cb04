// Trajectory text (TUM and KITTI readers, io/trajectory) and intrinsics.yaml (io/sequence) on the
// same bytes. Rejections must be bodyslam::Error; what is accepted must be finite, and a TUM
// trajectory must survive a write/read round trip.
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "bodyslam/core/error.h"
#include "bodyslam/io/sequence.h"
#include "bodyslam/io/trajectory.h"
#include "fuzz_support.h"

namespace {
void CheckFinite(const bodyslam::io::Trajectory& traj) {
  for (const auto& p : traj)
    if (!std::isfinite(p.timestamp) || !p.world_from_cam.matrix().allFinite()) __builtin_trap();
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  bodyslam::fuzz::QuietLogs();
  const auto path = bodyslam::fuzz::WriteInput("trajectory.txt", data, size);
  try {
    const auto traj = bodyslam::io::ReadTumTrajectory(path);
    CheckFinite(traj);
    const auto out = path.parent_path() / "roundtrip.txt";
    bodyslam::io::WriteTumTrajectory(out, traj);
    if (bodyslam::io::ReadTumTrajectory(out).size() != traj.size()) __builtin_trap();
  } catch (const bodyslam::Error&) {
  }
  try {
    CheckFinite(bodyslam::io::ReadKittiTrajectory(path));
  } catch (const bodyslam::Error&) {
  }
  try {
    const auto yaml = bodyslam::fuzz::WriteInput("intrinsics.yaml", data, size);
    (void)bodyslam::io::ReadIntrinsics(yaml);
  } catch (const bodyslam::Error&) {
  }
  return 0;
}
