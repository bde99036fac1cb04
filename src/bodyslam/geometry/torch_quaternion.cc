#include "bodyslam/geometry/torch_quaternion.h"

namespace bodyslam::geometry {
namespace {

void CheckLastDim(const torch::Tensor& t, int64_t size, const char* what) {
  TORCH_CHECK(t.dim() >= 1 && t.size(-1) == size, what, ": expected a tensor [..., ", size,
              "], got ", t.sizes());
}

// sqrt(max(x, 0)) with a finite gradient everywhere (the clamp keeps 1/sqrt(x) bounded).
torch::Tensor SqrtPositivePart(const torch::Tensor& x) {
  // 1e-30: representable in float32, and sqrt of it (1e-15) is far below any quaternion error.
  return torch::sqrt(torch::clamp_min(x, 1e-30));
}

}  // namespace

torch::Tensor NormalizeQuaternion(const torch::Tensor& q, double eps) {
  CheckLastDim(q, 4, "NormalizeQuaternion");
  return q / torch::clamp_min(q.norm(2, -1, /*keepdim=*/true), eps);
}

torch::Tensor QuaternionWxyzToRotation(const torch::Tensor& q_wxyz) {
  CheckLastDim(q_wxyz, 4, "QuaternionWxyzToRotation");
  const torch::Tensor q = NormalizeQuaternion(q_wxyz);
  const auto c = q.unbind(-1);
  const torch::Tensor &w = c[0], &x = c[1], &y = c[2], &z = c[3];
  const torch::Tensor xx = x * x, yy = y * y, zz = z * z;
  const torch::Tensor xy = x * y, xz = x * z, yz = y * z;
  const torch::Tensor wx = w * x, wy = w * y, wz = w * z;
  const torch::Tensor m = torch::stack({1 - 2 * (yy + zz), 2 * (xy - wz), 2 * (xz + wy),   //
                                        2 * (xy + wz), 1 - 2 * (xx + zz), 2 * (yz - wx),   //
                                        2 * (xz - wy), 2 * (yz + wx), 1 - 2 * (xx + yy)},  //
                                       -1);
  auto shape = q.sizes().vec();
  shape.back() = 3;
  shape.push_back(3);
  return m.reshape(shape);
}

torch::Tensor QuaternionXyzwToRotation(const torch::Tensor& q_xyzw) {
  CheckLastDim(q_xyzw, 4, "QuaternionXyzwToRotation");
  return QuaternionWxyzToRotation(QuaternionXyzwToWxyz(q_xyzw));
}

torch::Tensor RotationToQuaternionWxyz(const torch::Tensor& R) {
  TORCH_CHECK(R.dim() >= 2 && R.size(-1) == 3 && R.size(-2) == 3,
              "RotationToQuaternionWxyz: expected a tensor [..., 3, 3], got ", R.sizes());
  const auto batch = R.sizes().slice(0, R.dim() - 2).vec();
  const auto m = R.reshape({-1, 9}).unbind(-1);
  const torch::Tensor &m00 = m[0], &m01 = m[1], &m02 = m[2];
  const torch::Tensor &m10 = m[3], &m11 = m[4], &m12 = m[5];
  const torch::Tensor &m20 = m[6], &m21 = m[7], &m22 = m[8];

  // 2|w|, 2|x|, 2|y|, 2|z| from the diagonal.
  const torch::Tensor q_abs = SqrtPositivePart(torch::stack(
      {1 + m00 + m11 + m22, 1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22}, -1));
  const auto a = q_abs.unbind(-1);
  // Row k: 4 * q_k * (w, x, y, z) computed from off-diagonal terms, i.e. Shepperd's case k.
  const torch::Tensor candidates =
      torch::stack({torch::stack({a[0] * a[0], m21 - m12, m02 - m20, m10 - m01}, -1),
                    torch::stack({m21 - m12, a[1] * a[1], m10 + m01, m02 + m20}, -1),
                    torch::stack({m02 - m20, m10 + m01, a[2] * a[2], m12 + m21}, -1),
                    torch::stack({m10 - m01, m20 + m02, m21 + m12, a[3] * a[3]}, -1)},
                   -2);
  // Divide by 2 * 2|q_k|; the floor only matters for candidates that are never selected (the
  // selected one has |q_k| >= 1/2, so 2|q_k| >= 1).
  const torch::Tensor divided = candidates / (2.0 * torch::clamp_min(q_abs, 0.1)).unsqueeze(-1);
  // Pick the best-conditioned case (largest |q_k|) per element, branch-free.
  const torch::Tensor best = q_abs.argmax(-1);
  const torch::Tensor mask =
      torch::one_hot(best, 4).to(R.scalar_type()).unsqueeze(-1);  // [N, 4, 1]
  torch::Tensor q = (divided * mask).sum(-2);                     // [N, 4]
  // w >= 0, then unit norm (exact for rotation matrices; robust for slightly non-orthonormal R).
  const torch::Tensor sign =
      torch::where(q.select(-1, 0) < 0, -torch::ones_like(q_abs.select(-1, 0)),
                   torch::ones_like(q_abs.select(-1, 0)));
  q = NormalizeQuaternion(q * sign.unsqueeze(-1));
  auto shape = batch;
  shape.push_back(4);
  return q.reshape(shape);
}

torch::Tensor RotationToQuaternionXyzw(const torch::Tensor& R) {
  return QuaternionWxyzToXyzw(RotationToQuaternionWxyz(R));
}

torch::Tensor QuaternionWxyzToXyzw(const torch::Tensor& q_wxyz) {
  CheckLastDim(q_wxyz, 4, "QuaternionWxyzToXyzw");
  return torch::cat({q_wxyz.narrow(-1, 1, 3), q_wxyz.narrow(-1, 0, 1)}, -1);
}

torch::Tensor QuaternionXyzwToWxyz(const torch::Tensor& q_xyzw) {
  CheckLastDim(q_xyzw, 4, "QuaternionXyzwToWxyz");
  return torch::cat({q_xyzw.narrow(-1, 3, 1), q_xyzw.narrow(-1, 0, 3)}, -1);
}

}  // namespace bodyslam::geometry
