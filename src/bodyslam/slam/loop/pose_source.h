// Relative poses for the frame loop: the CycleVO pose network, or the ground-truth oracle of
// PoseSourceOptions (pose.source: groundtruth). Torch-free header.
#pragma once

#include <cstddef>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "bodyslam/geometry/pose.h"
#include "bodyslam/io/sequence.h"
#include "bodyslam/slam/loop/infer_options.h"

namespace bodyslam::slam {

class PoseSource {
 public:
  virtual ~PoseSource() = default;
  // prev_from_cur of the pairs (prev_index[i], cur_index[i]) whose images are prev[i], cur[i]
  // (BGR CV_8UC3); prev_index[i] < cur_index[i], normally cur_index[i] - 1 (more where frames were
  // skipped, input.on_bad_frame: skip); translation in the source's units (network units,
  // unscaled). One call = one batched network forward for cyclevo.
  virtual std::vector<geometry::Pose3> Estimate(const std::vector<size_t>& prev_index,
                                                const std::vector<size_t>& cur_index,
                                                const std::vector<cv::Mat>& prev,
                                                const std::vector<cv::Mat>& cur) = 0;
  // One line for the log.
  virtual std::string Describe() const = 0;
};

// cyclevo: loads options.checkpoint on `device` (Error naming the file); groundtruth: needs the
// sequence's groundtruth.txt (Error naming the sequence otherwise).
std::unique_ptr<PoseSource> MakePoseSource(const PoseSourceOptions& options,
                                           const io::Sequence& sequence, Device device);

// The oracle's relative poses for frames 1..n-1 (index k holds prev_from_cur of (k-1, k); index 0
// is the identity), deterministic in options.groundtruth_seed.
std::vector<geometry::Pose3> GroundTruthOraclePoses(const PoseSourceOptions& options,
                                                    const io::Trajectory& groundtruth);

}  // namespace bodyslam::slam
