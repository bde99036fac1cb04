// How each step M_k = [R_k, t_k] of the frame loop is formed from the pose source's prev_from_cur
// and the scale measurement: one class per mode (config key `fusion`, and pose.source: feature),
// the frame loop holds one (frame_loop.h, step 4).
//   ukf          the scale filter fuses CycleVO's translation with the metric measurement;
//                R_k = the rotation after ukf.rotation (rotation_fusion.h);
//   measurement  t_k = the measurement where there is one, else u_k times the last measured
//                |z| / |u|; R_k = the network's;
//   network      t_k = u_k, unscaled (pose-only mode forces it); R_k = the network's;
//   feature      no network (pose.source: feature): the measurement's full pose, or the previous
//                step again where there is none.
// Torch-free.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <optional>
#include <string>

#include "bodyslam/geometry/pose.h"
#include "bodyslam/slam/filter/rotation_fusion.h"
#include "bodyslam/slam/filter/scale_filter.h"
#include "bodyslam/slam/loop/infer_options.h"

namespace bodyslam::slam {

enum class FusionMode { kUkf, kMeasurement, kNetwork, kFeature };

// The mode of a run: network in pose-only mode, feature for pose.source: feature, else `fusion`.
FusionMode ChooseFusionMode(const InferOptions& options);
// "ukf" | "measurement" | "network" | "feature" (timing.json, the log).
const char* FusionModeName(FusionMode mode);

// What one frame pair gives the fusion.
struct FusionInput {
  geometry::Pose3 source;                   // the pose source's prev_from_cur (network units)
  std::optional<Measurement> z;             // the metric measurement, if any
  std::optional<geometry::Pose3> measured;  // the measurement's full prev_from_cur (metres)
  RotationFusionResult rotation;            // RotationFusion's output for this pair (F9)
};

// The step it forms.
struct FusionStep {
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d t_cov = Eigen::Matrix3d::Zero();  // the translation's covariance (graph edge)
  double rotation_sigma = 0;                        // the rotation's std (radians, graph edge)
  double scale = 0;      // the filter's scale after the step (ukf), else 0
  bool updated = false;  // the filter applied the measurement (ukf)
};

class TranslationFusion {
 public:
  virtual ~TranslationFusion() = default;
  // `frame` names the pair's second frame in log messages.
  virtual FusionStep Step(const FusionInput& in, const std::string& frame) = 0;
  // Whether the translations are metric yet (the map waits for it).
  virtual bool ScaleKnown() const = 0;
  // Metres per network unit by now (frames held before the first measurement are rescaled by
  // Scale() / ukf.initial_scale).
  virtual double Scale() const = 0;
  // One line for the log at the end of the run, or empty.
  virtual std::string Summary() const { return {}; }
  virtual FusionMode mode() const = 0;
};

std::unique_ptr<TranslationFusion> MakeTranslationFusion(FusionMode mode,
                                                         const InferOptions& options);

}  // namespace bodyslam::slam
