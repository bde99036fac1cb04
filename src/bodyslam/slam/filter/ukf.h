// A small generic unscented Kalman filter core (dense, dynamic size; states of a few entries).
//
// (F1) Merwe's scaled sigma points (Van der Merwe 2004; Wan & van der Merwe 2000) for a state of
//      size n with mean x and covariance P:
//        lambda = alpha^2 (n + kappa) - n,   L = chol((n + lambda) P)   (lower, L L^T)
//        X_0 = x,  X_i = x + L_i,  X_{n+i} = x - L_i   (L_i the i-th column)
//        Wm_0 = lambda / (n + lambda),  Wc_0 = Wm_0 + (1 - alpha^2 + beta),
//        Wm_i = Wc_i = 1 / (2 (n + lambda)).
// (F2) Prediction through x' = f(x):  x^- = sum Wm_i f(X_i),
//        P^- = sum Wc_i (f(X_i) - x^-)(f(X_i) - x^-)^T + Q.
// (F3) Update with z = h(x) + v, v ~ N(0, R): sigma points of (x^-, P^-), Z_i = h(X_i),
//        z^ = sum Wm_i Z_i,  S = sum Wc_i (Z_i - z^)(Z_i - z^)^T + R,
//        C = sum Wc_i (X_i - x^-)(Z_i - z^)^T,  K = C S^-1,
//        x^+ = x^- + K (z - z^),  P^+ = P^- - K S K^T.
// Covariances are symmetrised after every step, and the Cholesky factor of (F1) adds a growing
// diagonal jitter when P has lost positive definiteness to rounding.
#pragma once

#include <Eigen/Core>
#include <functional>

namespace bodyslam::slam {

struct SigmaParams {
  double alpha = 1.0;
  double beta = 2.0;
  double kappa = 0.0;
};

// Sigma points (columns) of (x, P) and their weights, (F1).
struct SigmaPoints {
  Eigen::MatrixXd points;  // n x (2n + 1)
  Eigen::VectorXd wm, wc;  // 2n + 1 mean and covariance weights
};

// Lower Cholesky factor of the symmetric matrix `a`. When the factorisation fails, retries with
// a + jitter I, jitter starting at 1e-12 * max(mean diagonal, 1e-300) and growing 10x per try
// (at most 12 tries); throws bodyslam::Error when `a` is not finite or no try succeeds.
Eigen::MatrixXd CholeskyWithJitter(const Eigen::MatrixXd& a);

SigmaPoints MakeSigmaPoints(const Eigen::VectorXd& x, const Eigen::MatrixXd& P,
                            const SigmaParams& params);

// (a + a^T) / 2.
Eigen::MatrixXd Symmetrized(const Eigen::MatrixXd& a);

using ProcessFunction = std::function<Eigen::VectorXd(const Eigen::VectorXd&)>;
using MeasurementFunction = std::function<Eigen::VectorXd(const Eigen::VectorXd&)>;

// (F2): replaces (x, P) by the predicted mean and covariance. f may change the state's size.
void UkfPredict(Eigen::VectorXd& x, Eigen::MatrixXd& P, const ProcessFunction& f,
                const Eigen::MatrixXd& Q, const SigmaParams& params);

struct UkfInnovation {
  Eigen::VectorXd innovation;  // z - z^
  Eigen::MatrixXd S;           // innovation covariance
  double nis = 0;              // normalised innovation squared, innovation^T S^-1 innovation
};

// The innovation of (F3) without applying it (for gating).
UkfInnovation UkfInnovationOf(const Eigen::VectorXd& x, const Eigen::MatrixXd& P,
                              const MeasurementFunction& h, const Eigen::VectorXd& z,
                              const Eigen::MatrixXd& R, const SigmaParams& params);

// (F3): replaces (x, P) by the posterior; returns the innovation it applied.
UkfInnovation UkfUpdate(Eigen::VectorXd& x, Eigen::MatrixXd& P, const MeasurementFunction& h,
                        const Eigen::VectorXd& z, const Eigen::MatrixXd& R,
                        const SigmaParams& params);

}  // namespace bodyslam::slam
