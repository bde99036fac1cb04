#include "bodyslam/slam/filter/ukf.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>

#include "bodyslam/core/error.h"

namespace bodyslam::slam {

Eigen::MatrixXd Symmetrized(const Eigen::MatrixXd& a) { return 0.5 * (a + a.transpose()); }

Eigen::MatrixXd CholeskyWithJitter(const Eigen::MatrixXd& a) {
  if (!a.allFinite()) throw Error("UKF: covariance has non-finite entries");
  const Eigen::Index n = a.rows();
  const Eigen::MatrixXd sym = Symmetrized(a);
  Eigen::LLT<Eigen::MatrixXd> llt(sym);
  if (llt.info() == Eigen::Success) return llt.matrixL();
  const double mean_diag = std::max(sym.diagonal().cwiseAbs().mean(), 1e-300);
  double jitter = 1e-12 * mean_diag;
  constexpr int kMaxTries = 12;
  for (int i = 0; i < kMaxTries; ++i, jitter *= 10) {
    llt.compute(sym + jitter * Eigen::MatrixXd::Identity(n, n));
    if (llt.info() == Eigen::Success) return llt.matrixL();
  }
  throw Error(Str("UKF: covariance is not positive definite even with jitter ", jitter / 10));
}

SigmaPoints MakeSigmaPoints(const Eigen::VectorXd& x, const Eigen::MatrixXd& P,
                            const SigmaParams& params) {
  const Eigen::Index n = x.size();
  const double lambda = params.alpha * params.alpha * (n + params.kappa) - n;
  const Eigen::MatrixXd L = CholeskyWithJitter((n + lambda) * P);
  SigmaPoints s;
  s.points.resize(n, 2 * n + 1);
  s.points.col(0) = x;
  for (Eigen::Index i = 0; i < n; ++i) {
    s.points.col(1 + i) = x + L.col(i);
    s.points.col(1 + n + i) = x - L.col(i);
  }
  s.wm = Eigen::VectorXd::Constant(2 * n + 1, 1.0 / (2.0 * (n + lambda)));
  s.wc = s.wm;
  s.wm(0) = lambda / (n + lambda);
  s.wc(0) = s.wm(0) + (1.0 - params.alpha * params.alpha + params.beta);
  return s;
}

namespace {

// Weighted mean and covariance (about that mean) of the columns of Y.
void MeanAndCovariance(const Eigen::MatrixXd& Y, const SigmaPoints& s, Eigen::VectorXd& mean,
                       Eigen::MatrixXd& cov) {
  mean = Y * s.wm;
  const Eigen::MatrixXd d = Y.colwise() - mean;
  cov = d * s.wc.asDiagonal() * d.transpose();
}

Eigen::MatrixXd Propagate(const Eigen::MatrixXd& X,
                          const std::function<Eigen::VectorXd(const Eigen::VectorXd&)>& f) {
  Eigen::MatrixXd Y;
  for (Eigen::Index i = 0; i < X.cols(); ++i) {
    const Eigen::VectorXd y = f(X.col(i));
    if (i == 0) Y.resize(y.size(), X.cols());
    Y.col(i) = y;
  }
  return Y;
}

struct Cross {
  UkfInnovation inn;
  Eigen::MatrixXd C;
};

Cross Innovation(const Eigen::VectorXd& x, const Eigen::MatrixXd& P, const MeasurementFunction& h,
                 const Eigen::VectorXd& z, const Eigen::MatrixXd& R, const SigmaParams& params) {
  const SigmaPoints s = MakeSigmaPoints(x, P, params);
  const Eigen::MatrixXd Z = Propagate(s.points, h);
  if (Z.rows() != z.size() || R.rows() != z.size() || R.cols() != z.size())
    throw Error(Str("UKF update: measurement of size ", z.size(), " but h gives ", Z.rows(),
                    " and R is ", R.rows(), "x", R.cols()));
  Eigen::VectorXd z_hat;
  Eigen::MatrixXd S;
  MeanAndCovariance(Z, s, z_hat, S);
  Cross out;
  out.inn.S = Symmetrized(S + R);
  out.inn.innovation = z - z_hat;
  const Eigen::MatrixXd dX = s.points.colwise() - x;
  const Eigen::MatrixXd dZ = Z.colwise() - z_hat;
  out.C = dX * s.wc.asDiagonal() * dZ.transpose();
  out.inn.nis = out.inn.innovation.dot(out.inn.S.ldlt().solve(out.inn.innovation));
  return out;
}

}  // namespace

void UkfPredict(Eigen::VectorXd& x, Eigen::MatrixXd& P, const ProcessFunction& f,
                const Eigen::MatrixXd& Q, const SigmaParams& params) {
  const SigmaPoints s = MakeSigmaPoints(x, P, params);
  const Eigen::MatrixXd Y = Propagate(s.points, f);
  if (Q.rows() != Y.rows() || Q.cols() != Y.rows())
    throw Error(
        Str("UKF predict: state of size ", Y.rows(), " but Q is ", Q.rows(), "x", Q.cols()));
  Eigen::MatrixXd cov;
  MeanAndCovariance(Y, s, x, cov);
  P = Symmetrized(cov + Q);
}

UkfInnovation UkfInnovationOf(const Eigen::VectorXd& x, const Eigen::MatrixXd& P,
                              const MeasurementFunction& h, const Eigen::VectorXd& z,
                              const Eigen::MatrixXd& R, const SigmaParams& params) {
  return Innovation(x, P, h, z, R, params).inn;
}

UkfInnovation UkfUpdate(Eigen::VectorXd& x, Eigen::MatrixXd& P, const MeasurementFunction& h,
                        const Eigen::VectorXd& z, const Eigen::MatrixXd& R,
                        const SigmaParams& params) {
  const Cross c = Innovation(x, P, h, z, R, params);
  const Eigen::LDLT<Eigen::MatrixXd> S_ldlt(c.inn.S);
  // K = C S^-1 = (S^-1 C^T)^T (S symmetric).
  const Eigen::MatrixXd K = S_ldlt.solve(c.C.transpose()).transpose();
  x += K * c.inn.innovation;
  P = Symmetrized(P - K * c.inn.S * K.transpose());
  return c.inn;
}

}  // namespace bodyslam::slam
