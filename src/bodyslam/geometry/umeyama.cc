#include "bodyslam/geometry/umeyama.h"

#include <Eigen/SVD>

#include "bodyslam/core/error.h"

namespace bodyslam::geometry {
namespace {

// Relative thresholds for degeneracy. evo compares singular values with the absolute machine
// epsilon; a relative test also catches near-collinear input whose tiny singular values are
// rounding noise above epsilon, and does not depend on the units of the points.
constexpr double kRelativeVariance = 1e-24;  // sigma_src^2 vs the squared coordinate magnitude
constexpr double kRelativeSingular = 1e-12;  // second singular value vs the first

}  // namespace

Sim3 Umeyama(const Eigen::Matrix3Xd& src, const Eigen::Matrix3Xd& dst, bool with_scale) {
  if (src.cols() != dst.cols()) {
    throw Error(
        Str("Umeyama: the point sets differ in size (", src.cols(), " vs ", dst.cols(), ")"));
  }
  const Eigen::Index n = src.cols();
  if (n < 3) throw Error(Str("Umeyama: needs at least 3 point pairs, got ", n));
  if (!src.allFinite() || !dst.allFinite()) throw Error("Umeyama: non-finite point coordinates");

  // Means (Umeyama eq. 34, 35), variance of src (eq. 36), covariance (eq. 38).
  const Eigen::Vector3d mean_src = src.rowwise().mean();
  const Eigen::Vector3d mean_dst = dst.rowwise().mean();
  const Eigen::Matrix3Xd src_c = src.colwise() - mean_src;
  const Eigen::Matrix3Xd dst_c = dst.colwise() - mean_dst;
  const double sigma_src = src_c.squaredNorm() / static_cast<double>(n);
  const double magnitude = std::max(1.0, src.cwiseAbs().maxCoeff());
  if (!(sigma_src > kRelativeVariance * magnitude * magnitude)) {
    throw Error(Str("Umeyama: the source points have zero variance (all ", n,
                    " points coincide); alignment is not possible"));
  }
  const Eigen::Matrix3d cov = dst_c * src_c.transpose() / static_cast<double>(n);

  // SVD (between eq. 38 and 39); degenerate when the covariance has rank < 2 (m - 1).
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(cov, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d d = svd.singularValues();
  if (!(d(0) > 0.0) || !(d(1) > kRelativeSingular * d(0))) {
    throw Error(Str("Umeyama: degenerate covariance rank (singular values ", d.transpose(),
                    "; collinear or coincident points); alignment is not possible"));
  }
  const Eigen::Matrix3d& U = svd.matrixU();
  const Eigen::Matrix3d& V = svd.matrixV();

  // S (eq. 43): a reflection fix so R is a proper rotation.
  Eigen::Vector3d s_diag(1.0, 1.0, 1.0);
  if (U.determinant() * V.determinant() < 0.0) s_diag(2) = -1.0;

  Sim3 result;
  result.rotation = U * s_diag.asDiagonal() * V.transpose();    // eq. 40
  result.scale = with_scale ? d.dot(s_diag) / sigma_src : 1.0;  // eq. 42: trace(D S) / sigma
  result.translation = mean_dst - result.scale * (result.rotation * mean_src);  // eq. 41
  return result;
}

}  // namespace bodyslam::geometry
