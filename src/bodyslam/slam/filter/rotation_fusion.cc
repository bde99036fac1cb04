#include "bodyslam/slam/filter/rotation_fusion.h"

#include <cmath>

#include "bodyslam/core/error.h"
#include "bodyslam/geometry/rotation.h"
#include "bodyslam/slam/filter/updater.h"

namespace bodyslam::slam {

RotationFusionResult FuseRotation(const UkfOptions& o, const Eigen::Matrix3d& R_n,
                                  const Eigen::Matrix3d* R_m, int inliers, double rmse_px) {
  if (!R_n.allFinite()) throw Error("FuseRotation: non-finite CycleVO rotation");
  constexpr double kDegToRad = M_PI / 180.0;
  const double var_n = std::pow(o.rotation_sigma_deg * kDegToRad, 2);
  RotationFusionResult r;
  r.R = R_n;
  r.sigma_rad = std::sqrt(var_n);
  if (o.rotation == "network" || R_m == nullptr) return r;
  if (!R_m->allFinite()) throw Error("FuseRotation: non-finite measured rotation");
  const double var_m = std::pow(o.measurement_rotation_sigma_deg * kDegToRad, 2) *
                       QualityFactor(o, inliers, rmse_px);
  if (o.rotation == "measured") {  // (F10)
    r.gain = 1.0;
    r.R = geometry::ProjectToSO3(*R_m);
    r.sigma_rad = std::sqrt(var_m);
    return r;
  }
  // (F9)
  r.gain = var_n / (var_n + var_m);
  const Eigen::Vector3d z = geometry::LogSO3(*R_m * R_n.transpose());
  r.R = geometry::ProjectToSO3(geometry::ExpSO3(r.gain * z) * R_n);
  r.sigma_rad = std::sqrt((1.0 - r.gain) * var_n);
  return r;
}

}  // namespace bodyslam::slam
