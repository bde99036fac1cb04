// The generic UKF core: sigma points, and equality with the Kalman filter on a linear model.
#include "bodyslam/slam/filter/ukf.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <random>

#include "bodyslam/core/error.h"

namespace bodyslam::slam {
namespace {

Eigen::MatrixXd RandomSpd(int n, std::mt19937& rng) {
  std::normal_distribution<double> g(0, 1);
  Eigen::MatrixXd a(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) a(i, j) = g(rng);
  return a * a.transpose() + 0.1 * Eigen::MatrixXd::Identity(n, n);
}

TEST(UkfCore, SigmaPointsReproduceMeanAndCovariance) {
  std::mt19937 rng(1);
  for (const SigmaParams p :
       {SigmaParams{1.0, 2.0, 0.0}, SigmaParams{1e-3, 2.0, 0.0}, SigmaParams{0.5, 2.0, 1.0}}) {
    const Eigen::MatrixXd P = RandomSpd(4, rng);
    const Eigen::VectorXd x = Eigen::VectorXd::LinSpaced(4, -1, 2);
    const SigmaPoints s = MakeSigmaPoints(x, P, p);
    ASSERT_EQ(s.points.cols(), 9);
    EXPECT_NEAR(s.wm.sum(), 1.0, 1e-9);  // tiny alpha: weights of +-1e6 cancel
    const Eigen::VectorXd mean = s.points * s.wm;
    const Eigen::MatrixXd d = s.points.colwise() - x;
    const Eigen::MatrixXd cov = d * s.wc.asDiagonal() * d.transpose();
    EXPECT_LT((mean - x).norm(), 1e-9);
    // The centre point has zero deviation, so Wc_0 does not enter the covariance.
    EXPECT_LT((cov - P).norm(), 1e-8 * P.norm()) << "alpha " << p.alpha;
  }
}

TEST(UkfCore, CholeskyJitterRescuesSemiDefiniteAndRejectsIndefinite) {
  Eigen::MatrixXd semi = Eigen::MatrixXd::Zero(3, 3);
  semi(0, 0) = 1.0;  // rank 1: plain LLT fails
  const Eigen::MatrixXd L = CholeskyWithJitter(semi);
  EXPECT_LT((L * L.transpose() - semi).norm(), 1e-6);
  Eigen::MatrixXd indefinite = Eigen::MatrixXd::Identity(2, 2);
  indefinite(1, 1) = -1.0;
  EXPECT_THROW(CholeskyWithJitter(indefinite), Error);
  Eigen::MatrixXd nan = Eigen::MatrixXd::Identity(2, 2);
  nan(0, 1) = std::nan("");
  EXPECT_THROW(CholeskyWithJitter(nan), Error);
}

// With f and h linear the unscented transform is exact: the UKF must equal the KF closed form,
//   x^- = F x + B u,  P^- = F P F^T + Q,  K = P^- H^T (H P^- H^T + R)^-1,
//   x^+ = x^- + K (z - H x^-),  P^+ = (I - K H) P^-.
TEST(UkfCore, LinearModelEqualsKalmanFilterClosedForm) {
  std::mt19937 rng(7);
  std::normal_distribution<double> g(0, 1);
  const int n = 4, m = 2;
  const double dt = 0.1;
  Eigen::MatrixXd F = Eigen::MatrixXd::Identity(n, n);
  F(0, 2) = dt;
  F(1, 3) = dt;
  F(2, 3) = 0.05;
  Eigen::MatrixXd B(n, 1);
  B << 0.0, 0.5, 0.1, -0.2;
  Eigen::MatrixXd H(m, n);
  H << 1, 0, 0.3, 0, 0, 1, 0, -0.1;
  const Eigen::MatrixXd Q = 0.01 * RandomSpd(n, rng);
  const Eigen::MatrixXd R = 0.1 * RandomSpd(m, rng);

  for (const SigmaParams p : {SigmaParams{1.0, 2.0, 0.0}, SigmaParams{1e-2, 2.0, 0.0}}) {
    Eigen::VectorXd x_ukf = Eigen::VectorXd::Zero(n), x_kf = x_ukf;
    Eigen::MatrixXd P_ukf = Eigen::MatrixXd::Identity(n, n), P_kf = P_ukf;
    for (int k = 0; k < 30; ++k) {
      const double u = std::sin(0.3 * k);
      const auto f = [&](const Eigen::VectorXd& x) -> Eigen::VectorXd { return F * x + B * u; };
      const auto h = [&](const Eigen::VectorXd& x) -> Eigen::VectorXd { return H * x; };
      Eigen::VectorXd z(m);
      z << g(rng), g(rng);

      UkfPredict(x_ukf, P_ukf, f, Q, p);
      x_kf = F * x_kf + B * u;
      P_kf = F * P_kf * F.transpose() + Q;
      ASSERT_LT((x_ukf - x_kf).norm(), 1e-9 * (1 + x_kf.norm())) << "predict, step " << k;
      ASSERT_LT((P_ukf - P_kf).norm(), 1e-9 * P_kf.norm()) << "predict, step " << k;

      if (k % 3 == 2) continue;  // some prediction-only steps
      UkfUpdate(x_ukf, P_ukf, h, z, R, p);
      const Eigen::MatrixXd S = H * P_kf * H.transpose() + R;
      const Eigen::MatrixXd K = P_kf * H.transpose() * S.inverse();
      x_kf = x_kf + K * (z - H * x_kf);
      P_kf = (Eigen::MatrixXd::Identity(n, n) - K * H) * P_kf;
      ASSERT_LT((x_ukf - x_kf).norm(), 1e-8 * (1 + x_kf.norm())) << "update, step " << k;
      ASSERT_LT((P_ukf - P_kf).norm(), 1e-8 * P_kf.norm()) << "update, step " << k;
    }
  }
}

}  // namespace
}  // namespace bodyslam::slam
