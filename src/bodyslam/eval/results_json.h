// JSON documents of `bodyslam eval traj` and `bodyslam eval depth`. The layout docs/architecture.md
// gives ("What the commands write") comes first; the extra fields are additive (readers of the
// fixed layout ignore them):
//   traj: {"scale", "pairs", "ate", "rte", "rre_deg", "ape_rot_deg"} (STATS = {"rmse", "mean",
//         "median", "std", "min", "max", "n"}) + "protocol", "align", "delta", "delta_unit",
//         "alignment" {"scale", "rotation" (row-major 3x3), "translation"}, and with per-sample
//         data: "errors" {"timestamps", "ate", "ape_rot_deg", "rpe_pairs", "rte", "rre_deg"},
//         "trajectory" {"timestamps", "gt_xyz", "est_xyz"} (associated, aligned estimate).
//   depth: {"abs_rel", "sq_rel", "rmse", "rmse_log", "a1", "a2", "a3", "n_images"} (means) +
//          "per_image": [{"name", the seven metrics, "valid_pixels", "scale_ratio"}], "skipped".
#pragma once

#include <string>

#include "bodyslam/eval/depth_metrics.h"
#include "bodyslam/eval/trajectory_metrics.h"

namespace bodyslam::eval {

struct TrajectoryJsonOptions {
  bool per_sample = true;  // write "errors" and "trajectory"
  double delta = 1;
  DeltaUnit delta_unit = DeltaUnit::kFrames;
};

// Pretty-printed JSON text (2-space indent; numbers in the shortest form that round-trips, NaN as
// null).
std::string TrajectoryResultJson(const TrajectoryEvalResult& result,
                                 const TrajectoryJsonOptions& options = {});
std::string DepthResultJson(const DepthEvalResult& result);

}  // namespace bodyslam::eval
