#include "bodyslam/geometry/torch_quaternion.h"

#include <gtest/gtest.h>

#include "bodyslam/geometry/rotation.h"

namespace bodyslam::geometry {
namespace {

const auto kDouble = torch::TensorOptions().dtype(torch::kFloat64);

Eigen::Matrix3d ToEigen(const torch::Tensor& R) {
  const torch::Tensor c = R.to(torch::kFloat64).contiguous();
  Eigen::Matrix3d m;
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k) m(r, k) = c[r][k].item<double>();
  return m;
}

// Unit quaternions, w first, with w >= 0, including axis-aligned and 180-degree cases.
torch::Tensor TestQuaternionsWxyz() {
  torch::Tensor q = torch::randn({200, 4}, kDouble);
  q = q / q.norm(2, -1, true);
  const torch::Tensor special =
      torch::tensor({1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0,  0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0,
                     0.0, 1.0, 0.0, 0.6, 0.8, 0.0, 1e-9, 0.0, 0.0, 1.0, 0.5, 0.5, 0.5, 0.5},
                    kDouble)
          .reshape({-1, 4});
  q = torch::cat({q, special / special.norm(2, -1, true)}, 0);
  return torch::where(q.select(-1, 0).unsqueeze(-1) < 0, -q, q);
}

TEST(TorchQuaternion, AgreesWithEigen) {
  torch::manual_seed(0);
  const torch::Tensor q = TestQuaternionsWxyz();
  const torch::Tensor R = QuaternionWxyzToRotation(q);
  ASSERT_EQ(R.sizes(), (std::vector<int64_t>{q.size(0), 3, 3}));
  for (int64_t i = 0; i < q.size(0); ++i) {
    const Eigen::Quaterniond qe =
        QuaternionFromWxyz(q[i][0].item<double>(), q[i][1].item<double>(), q[i][2].item<double>(),
                           q[i][3].item<double>());
    EXPECT_LT((ToEigen(R[i]) - qe.toRotationMatrix()).norm(), 1e-12) << "sample " << i;
  }
  // The x-first variant is the same rotation with the components reordered.
  const torch::Tensor R2 = QuaternionXyzwToRotation(QuaternionWxyzToXyzw(q));
  EXPECT_TRUE(torch::allclose(R, R2, 0, 1e-15));
  EXPECT_TRUE(torch::equal(QuaternionXyzwToWxyz(QuaternionWxyzToXyzw(q)), q));
}

TEST(TorchQuaternion, RotationsAreOrthonormal) {
  torch::manual_seed(1);
  const torch::Tensor q = torch::randn({7, 5, 4}, kDouble) * 3.0;  // not unit: normalised inside
  const torch::Tensor R = QuaternionWxyzToRotation(q);
  ASSERT_EQ(R.sizes(), (std::vector<int64_t>{7, 5, 3, 3}));
  const torch::Tensor eye = torch::eye(3, kDouble).expand({7, 5, 3, 3});
  EXPECT_TRUE(torch::allclose(torch::matmul(R.transpose(-1, -2), R), eye, 0, 1e-12));
  EXPECT_TRUE(torch::allclose(torch::det(R), torch::ones({7, 5}, kDouble), 0, 1e-12));
}

TEST(TorchQuaternion, QuaternionRotationQuaternionRoundTrip) {
  torch::manual_seed(2);
  const torch::Tensor q = TestQuaternionsWxyz();
  const torch::Tensor back = RotationToQuaternionWxyz(QuaternionWxyzToRotation(q));
  // Sign-normalised (w >= 0); at w == 0 the sign is ambiguous, so compare up to sign there.
  const torch::Tensor err = torch::minimum((back - q).norm(2, -1), (back + q).norm(2, -1));
  EXPECT_LT(err.max().item<double>(), 1e-12);
  EXPECT_GE(back.select(-1, 0).min().item<double>(), 0.0);
  const torch::Tensor generic = q.select(-1, 0) > 1e-6;
  EXPECT_LT((back - q).norm(2, -1).masked_select(generic).max().item<double>(), 1e-12);
  // Xyzw variant.
  const torch::Tensor back_xyzw = RotationToQuaternionXyzw(QuaternionWxyzToRotation(q));
  EXPECT_TRUE(torch::allclose(back_xyzw, QuaternionWxyzToXyzw(back), 0, 1e-15));
}

TEST(TorchQuaternion, AgreesWithEigenMatrixToQuaternion) {
  torch::manual_seed(3);
  const torch::Tensor q = TestQuaternionsWxyz();
  const torch::Tensor R = QuaternionWxyzToRotation(q);
  const torch::Tensor ours = RotationToQuaternionWxyz(R);
  for (int64_t i = 0; i < q.size(0); ++i) {
    const Eigen::Quaterniond e = CanonicalQuaternion(Eigen::Quaterniond(ToEigen(R[i])));
    const Eigen::Vector4d o(ours[i][0].item<double>(), ours[i][1].item<double>(),
                            ours[i][2].item<double>(), ours[i][3].item<double>());
    const Eigen::Vector4d ew = QuaternionToWxyz(e);
    EXPECT_LT(std::min((o - ew).norm(), (o + ew).norm()), 1e-12) << "sample " << i;
  }
}

// Central finite differences of sum(f(x) * weights) against autograd, in double precision.
void GradCheck(const std::function<torch::Tensor(const torch::Tensor&)>& f, torch::Tensor x,
               double tol) {
  x = x.detach().clone().set_requires_grad(true);
  const torch::Tensor y = f(x);
  const torch::Tensor weights = torch::randn(y.sizes(), kDouble);
  const torch::Tensor grad = torch::autograd::grad({(y * weights).sum()}, {x})[0];
  ASSERT_TRUE(grad.defined());
  const double h = 1e-6;
  torch::NoGradGuard no_grad;
  const torch::Tensor flat = x.detach().clone().reshape({-1});
  double max_err = 0;
  for (int64_t i = 0; i < flat.numel(); ++i) {
    torch::Tensor plus = flat.clone(), minus = flat.clone();
    plus[i] += h;
    minus[i] -= h;
    const double fp = (f(plus.reshape(x.sizes())) * weights).sum().item<double>();
    const double fm = (f(minus.reshape(x.sizes())) * weights).sum().item<double>();
    const double numeric = (fp - fm) / (2 * h);
    const double analytic = grad.reshape({-1})[i].item<double>();
    max_err = std::max(max_err, std::abs(numeric - analytic) / std::max(1.0, std::abs(numeric)));
  }
  EXPECT_LT(max_err, tol);
}

TEST(TorchQuaternion, GradientsMatchFiniteDifferences) {
  torch::manual_seed(4);
  // Raw (non-unit) quaternions as a network emits them.
  GradCheck(QuaternionWxyzToRotation, torch::randn({6, 4}, kDouble), 1e-7);
  GradCheck(QuaternionXyzwToRotation, torch::randn({6, 4}, kDouble), 1e-7);
  GradCheck([](const torch::Tensor& q) { return NormalizeQuaternion(q); },
            torch::randn({6, 4}, kDouble), 1e-7);
  // Matrix -> quaternion at rotations exercising each of Shepperd's four cases (largest of w, x,
  // y, z), perturbed in all 9 entries (the function is smooth off SO(3) too).
  const torch::Tensor q = torch::tensor({0.9, 0.1, -0.3, 0.2, 0.1, 0.9, 0.3, -0.2, 0.2, -0.1, 0.9,
                                         0.3, 0.3, 0.2, -0.1, 0.9},
                                        kDouble)
                              .reshape({4, 4});
  const torch::Tensor R = QuaternionWxyzToRotation(q);
  GradCheck(RotationToQuaternionWxyz, R, 1e-7);
}

TEST(TorchQuaternion, GradientIsFiniteAtIdentityAndHalfTurn) {
  const torch::Tensor R = torch::stack(
      {torch::eye(3, kDouble), torch::diag(torch::tensor({1.0, -1.0, -1.0}, kDouble))});
  const torch::Tensor x = R.clone().set_requires_grad(true);
  const torch::Tensor g = torch::autograd::grad({RotationToQuaternionWxyz(x).sum()}, {x})[0];
  EXPECT_TRUE(torch::isfinite(g).all().item<bool>());
  const torch::Tensor q0 = torch::zeros({2, 4}, kDouble).set_requires_grad(true);
  const torch::Tensor g0 = torch::autograd::grad({NormalizeQuaternion(q0).sum()}, {q0})[0];
  EXPECT_TRUE(torch::isfinite(g0).all().item<bool>());
}

TEST(TorchQuaternion, Float32Works) {
  const torch::Tensor q = torch::tensor({0.7f, 0.1f, 0.5f, -0.2f}).reshape({1, 4});
  const torch::Tensor R = QuaternionWxyzToRotation(q);
  EXPECT_EQ(R.scalar_type(), torch::kFloat32);
  const torch::Tensor back = RotationToQuaternionWxyz(R);
  EXPECT_TRUE(torch::allclose(back, q / q.norm(), 0, 1e-6));
}

}  // namespace
}  // namespace bodyslam::geometry
