#include "bodyslam/sim/tube.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

#include "bodyslam/core/error.h"

namespace bodyslam::sim {
long g_locate_calls = 0, g_locate_iters = 0, g_steps = 0;
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kTwoPi = 2.0 * kPi;
// Smallest ray step (metres): sphere tracing slows down geometrically near the wall; a sign change
// is then bracketed and refined. Only wall features thinner than this along the ray can be missed.
constexpr double kMinStep = 2e-5;
// Safety factor on the sampled derivative bounds of the radius.
constexpr double kLipschitzSafety = 1.25;
// Wavelength (m) of the peristaltic wave when the wall deforms.
constexpr double kDeformWavelength = 0.08;

struct Wave {
  double amplitude, k, phase;
};

std::vector<Wave> MakeWaves(SplitMix64& rng, int count, double wavelength, double spread_lo,
                            double spread_hi) {
  std::vector<Wave> waves;
  for (int i = 0; i < count; ++i) {
    Wave w;
    w.amplitude = rng.Uniform(0.5, 1.0);
    w.k = kTwoPi / (wavelength * rng.Uniform(spread_lo, spread_hi));
    w.phase = rng.Uniform(0, kTwoPi);
    waves.push_back(w);
  }
  return waves;
}

// Sum of sinusoids normalised by the sum of amplitudes: in [-1, 1].
double EvalWaves(const std::vector<Wave>& waves, double s) {
  double sum = 0, norm = 0;
  for (const Wave& w : waves) {
    sum += w.amplitude * std::sin(w.k * s + w.phase);
    norm += w.amplitude;
  }
  return norm > 0 ? sum / norm : 0.0;
}

Eigen::Vector3d TangentFromAngles(double yaw, double pitch) {
  return {std::cos(pitch) * std::sin(yaw), std::sin(pitch), std::cos(pitch) * std::cos(yaw)};
}

inline double Smoothstep(double e0, double e1, double x) {
  const double t = std::clamp((x - e0) / (e1 - e0), 0.0, 1.0);
  return t * t * (3.0 - 2.0 * t);
}

inline double IntPow(double x, int n) {
  double r = 1.0;
  while (n > 0) {
    if (n & 1) r *= x;
    x *= x;
    n >>= 1;
  }
  return r;
}

}  // namespace

TubeScene::TubeScene(const SynthOptions& options, double length)
    : o_(options),
      tex_noise_(MixSeed(static_cast<uint64_t>(options.seed), 11)),
      vessel_noise_(MixSeed(static_cast<uint64_t>(options.seed), 12)),
      relief_noise_(MixSeed(static_cast<uint64_t>(options.seed), 13)) {
  SplitMix64 rng(MixSeed(static_cast<uint64_t>(o_.seed), 1));
  const int n = std::max(2, static_cast<int>(std::ceil(length / ds_)) + 1);
  tex_radius_ = 0.5 * (o_.radius_min + o_.radius_max);

  // Centreline tangent from yaw/pitch sums of sinusoids, scaled to the requested curvature.
  const auto yaw_waves = MakeWaves(rng, 3, o_.bend_wavelength, 0.6, 1.6);
  const auto pitch_waves = MakeWaves(rng, 3, o_.bend_wavelength, 0.6, 1.6);
  double scale = 0;
  auto tangent = [&](double s) {
    return TangentFromAngles(scale * EvalWaves(yaw_waves, s), scale * EvalWaves(pitch_waves, s));
  };
  auto max_curvature = [&]() {
    double best = 0;
    const double h = 0.25 * ds_;
    for (int i = 0; i < n; ++i) {
      const double s = i * ds_;
      best = std::max(best, (tangent(s + h) - tangent(s - h)).norm() / (2 * h));
    }
    return best;
  };
  if (o_.curvature > 0) {
    scale = 1.0;
    for (int it = 0; it < 4; ++it) {
      const double k = max_curvature();
      if (k <= 0) break;
      scale *= o_.curvature / k;
    }
  }
  max_curvature_ = max_curvature();

  const auto radius_waves = MakeWaves(rng, 3, o_.radius_wavelength, 0.5, 1.5);
  const auto fold_jitter = MakeWaves(rng, 2, 7.3 * o_.fold_spacing, 0.7, 1.4);
  const auto twist_waves = MakeWaves(rng, 2, 0.3, 0.7, 1.4);
  const double tri_phase0 = rng.Uniform(0, kTwoPi);
  const double gap_phase0 = tri_phase0 + rng.Uniform(-0.3, 0.3);

  nodes_.resize(n);
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (int i = 0; i < n; ++i) {
    const double s = i * ds_;
    Node& node = nodes_[i];
    if (i > 0) {  // Simpson's rule on the unit tangent
      const double sp = (i - 1) * ds_;
      c += ds_ / 6.0 * (tangent(sp) + 4.0 * tangent(sp + 0.5 * ds_) + tangent(s));
    }
    node.c = c;
    node.t = tangent(s).normalized();
    node.r_base = o_.radius_min +
                  (o_.radius_max - o_.radius_min) * (0.5 + 0.5 * EvalWaves(radius_waves, s));
    // Folds at integer fold_phase; the jitter (<= 0.25 / (2 pi) of a period per radian) keeps
    // the phase monotonic.
    node.fold_phase = s / o_.fold_spacing + 0.25 * EvalWaves(fold_jitter, s);
    const double twist = 0.4 * EvalWaves(twist_waves, s);
    node.tri_cos = std::cos(3.0 * (tri_phase0 + twist));
    node.tri_sin = std::sin(3.0 * (tri_phase0 + twist));
    node.gap_cos = std::cos(3.0 * (gap_phase0 + twist));
    node.gap_sin = std::sin(3.0 * (gap_phase0 + twist));
  }
  // Rotation-minimising frame by double reflection (Wang et al. 2008).
  {
    const Eigen::Vector3d t0 = nodes_[0].t;
    Eigen::Vector3d ref = std::abs(t0.x()) < 0.9 ? Eigen::Vector3d::UnitX()
                                                 : Eigen::Vector3d::UnitY();
    nodes_[0].n = (ref - ref.dot(t0) * t0).normalized();
    for (int i = 0; i + 1 < n; ++i) {
      const Eigen::Vector3d v1 = nodes_[i + 1].c - nodes_[i].c;
      const double c1 = v1.squaredNorm();
      const Eigen::Vector3d rl = nodes_[i].n - (2.0 / c1) * v1.dot(nodes_[i].n) * v1;
      const Eigen::Vector3d tl = nodes_[i].t - (2.0 / c1) * v1.dot(nodes_[i].t) * v1;
      const Eigen::Vector3d v2 = nodes_[i + 1].t - tl;
      const double c2 = v2.squaredNorm();
      Eigen::Vector3d r = c2 > 1e-30 ? Eigen::Vector3d(rl - (2.0 / c2) * v2.dot(rl) * v2) : rl;
      const Eigen::Vector3d& t1 = nodes_[i + 1].t;
      nodes_[i + 1].n = (r - r.dot(t1) * t1).normalized();
    }
  }

  // The normal-plane parametrisation needs every wall point closer to the centreline than the bend
  // radius, or the tube folds onto itself on the inside of a bend.
  if (max_curvature_ * o_.radius_max * (1.0 + o_.deformation_amplitude) > 0.7) {
    throw ConfigError("curvature",
                      Str("bends of curvature ", max_curvature_, "/m are too tight for radius_max ",
                          o_.radius_max, " m (need curvature * radius_max <= 0.7)"));
  }

  // Sampled bounds of the radius and its derivatives, for conservative ray steps.
  double floor = 1e9, max_rs = 0, max_rth = 0, max_r = 0;
  std::vector<double> times = {0.0};
  if (o_.deformation_amplitude > 0) {
    for (int k = 1; k < 8; ++k) times.push_back(o_.deformation_period * k / 8.0);
  }
  const int n_theta = 48;
  const double es = 0.25 * ds_, eth = 1e-3;
  for (int i = 0; i < n; ++i) {
    const double s = i * ds_;
    for (int j = 0; j < n_theta; ++j) {
      const double th = kTwoPi * j / n_theta;
      const double ct = std::cos(th), st = std::sin(th);
      for (double t : times) {
        const double r = Radius(s, ct, st, t);
        floor = std::min(floor, r);
        max_r = std::max(max_r, r);
        if (i > 0 && i + 1 < n) {
          max_rs = std::max(max_rs, std::abs(Radius(s + es, ct, st, t) -
                                             Radius(s - es, ct, st, t)) / (2 * es));
        }
        max_rth = std::max(max_rth, std::abs(Radius(s, std::cos(th + eth), std::sin(th + eth), t) -
                                             Radius(s, std::cos(th - eth), std::sin(th - eth), t)) /
                                        (2 * eth));
      }
    }
  }
  radius_floor_ = 0.98 * floor;
  // |grad s*| <= 1 / (1 - kappa rho) near the wall.
  const double ds_dx = 1.0 / std::max(0.2, 1.0 - max_curvature_ * 1.2 * max_r);
  lip_s_ = kLipschitzSafety * max_rs * ds_dx;
  lip_theta_ = kLipschitzSafety * max_rth;
}

void TubeScene::Interp(double s, Eigen::Vector3d* c, Eigen::Vector3d* dc, Eigen::Vector3d* ddc,
                       Node* scalars) const {
  const int n = static_cast<int>(nodes_.size());
  double x = (s - s0_) / ds_;
  int i = static_cast<int>(std::floor(x));
  i = std::clamp(i, 0, n - 2);
  const double u = x - i;
  const Node& a = nodes_[i];
  const Node& b = nodes_[i + 1];
  const double u2 = u * u, u3 = u2 * u;
  if (c) {
    const double h00 = 2 * u3 - 3 * u2 + 1, h10 = u3 - 2 * u2 + u, h01 = -2 * u3 + 3 * u2,
                 h11 = u3 - u2;
    *c = h00 * a.c + h01 * b.c + ds_ * (h10 * a.t + h11 * b.t);
  }
  if (dc) {
    const double d00 = 6 * u2 - 6 * u, d10 = 3 * u2 - 4 * u + 1, d01 = -6 * u2 + 6 * u,
                 d11 = 3 * u2 - 2 * u;
    *dc = (d00 * a.c + d01 * b.c) / ds_ + d10 * a.t + d11 * b.t;
  }
  if (ddc) {
    const double e00 = 12 * u - 6, e10 = 6 * u - 4, e01 = -12 * u + 6, e11 = 6 * u - 2;
    *ddc = (e00 * a.c + e01 * b.c) / (ds_ * ds_) + (e10 * a.t + e11 * b.t) / ds_;
  }
  if (scalars) {
    const double w = u;
    scalars->n = (1 - w) * a.n + w * b.n;
    scalars->r_base = (1 - w) * a.r_base + w * b.r_base;
    scalars->fold_phase = (1 - w) * a.fold_phase + w * b.fold_phase;
    scalars->tri_cos = (1 - w) * a.tri_cos + w * b.tri_cos;
    scalars->tri_sin = (1 - w) * a.tri_sin + w * b.tri_sin;
    scalars->gap_cos = (1 - w) * a.gap_cos + w * b.gap_cos;
    scalars->gap_sin = (1 - w) * a.gap_sin + w * b.gap_sin;
  }
}

TubeScene::CentreFrame TubeScene::Frame(double s) const {
  CentreFrame f;
  Eigen::Vector3d dc;
  Node sc;
  Interp(s, &f.c, &dc, nullptr, &sc);
  f.t = dc.normalized();
  f.n = (sc.n - sc.n.dot(f.t) * f.t).normalized();
  f.b = f.t.cross(f.n);
  return f;
}

double TubeScene::RadiusFromScalars(const Node& nd, double s, double ct, double st,
                                    double time) const {
  // cos(3 theta), sin(3 theta) from cos/sin of theta.
  const double c3 = ct * (4 * ct * ct - 3), s3 = st * (3 - 4 * st * st);
  const double tri = c3 * nd.tri_cos + s3 * nd.tri_sin;   // cos(3 (theta - psi_tri))
  const double gap = c3 * nd.gap_cos + s3 * nd.gap_sin;   // cos(3 (theta - psi_gap))
  const double phase = nd.fold_phase - std::floor(nd.fold_phase);
  const double bump = IntPow(0.5 + 0.5 * std::cos(kTwoPi * phase), o_.fold_sharpness);
  // Folds fade out towards the three taeniae (crescent-shaped haustral folds).
  const double g = 0.5 + 0.5 * gap;
  const double fold_extent = 1.0 - 0.75 * g * g;
  double r = nd.r_base * (1.0 + o_.triangularity * tri) *
             (1.0 - o_.fold_amplitude * bump * fold_extent);
  if (o_.deformation_amplitude > 0) {
    r *= 1.0 + o_.deformation_amplitude * (0.75 + 0.25 * ct) *
                   std::sin(kTwoPi * (time / o_.deformation_period - s / kDeformWavelength));
  }
  return r;
}

double TubeScene::Radius(double s, double ct, double st, double time) const {
  Node sc;
  Interp(s, nullptr, nullptr, nullptr, &sc);
  return RadiusFromScalars(sc, s, ct, st, time);
}

double TubeScene::BaseRadius(double s) const {
  Node sc;
  Interp(s, nullptr, nullptr, nullptr, &sc);
  return sc.r_base;
}

Eigen::Vector3d TubeScene::Point(double s, double theta, double time) const {
  const CentreFrame f = Frame(s);
  const double ct = std::cos(theta), st = std::sin(theta);
  return f.c + Radius(s, ct, st, time) * (ct * f.n + st * f.b);
}

Eigen::Vector3d TubeScene::Normal(double s, double theta, double time) const {
  const double es = 2e-5, eth = 2e-4;
  const Eigen::Vector3d ps = Point(s + es, theta, time) - Point(s - es, theta, time);
  const Eigen::Vector3d pt = Point(s, theta + eth, time) - Point(s, theta - eth, time);
  Eigen::Vector3d n = ps.cross(pt).normalized();
  const Eigen::Vector3d p = Point(s, theta, time);
  if (n.dot(Frame(s).c - p) < 0) n = -n;
  return n;
}

TubeScene::Local TubeScene::Locate(const Eigen::Vector3d& x, double s_guess, double time) const {
  Local l;
  double s = s_guess;
  const double lo = s_min(), hi = s_max();
  Eigen::Vector3d c, dc, ddc;
  ++g_locate_calls;
  for (int it = 0; it < 30; ++it) {
    ++g_locate_iters;
    Interp(s, &c, &dc, &ddc, nullptr);
    const Eigen::Vector3d d = x - c;
    const double g = d.dot(dc);
    double dg = -dc.squaredNorm() + d.dot(ddc);
    if (dg > -0.25 * dc.squaredNorm()) dg = -dc.squaredNorm();  // keep Newton pointed forward
    double step = -g / dg;
    step = std::clamp(step, -0.01, 0.01);
    s += step;
    if (s < lo || s > hi) return l;  // left the tabulated tube
    if (std::abs(step) < 1e-11) break;
  }
  Node sc;
  Interp(s, &c, &dc, nullptr, &sc);
  const Eigen::Vector3d t = dc.normalized();
  const Eigen::Vector3d nn = (sc.n - sc.n.dot(t) * t).normalized();
  const Eigen::Vector3d bb = t.cross(nn);
  const Eigen::Vector3d d = x - c;
  const double a = d.dot(nn), b = d.dot(bb);
  l.rho = std::hypot(a, b);
  if (l.rho > 1e-15) {
    l.cos_th = a / l.rho;
    l.sin_th = b / l.rho;
  }
  l.s = s;
  l.f = RadiusFromScalars(sc, s, l.cos_th, l.sin_th, time) - l.rho;
  l.valid = true;
  return l;
}

double TubeScene::ImplicitStep(const Local& l) const {
  // Two lower bounds on the distance to the wall: (1) every wall point has rho >= radius_floor and
  // rho is 1-Lipschitz; (2) F(x) / sup|grad F| over the ball of radius F around x, with
  // |grad F| <= 1 + |dr/ds| |grad s*| + |dr/dtheta| / rho and rho >= rho(x) - F in that ball.
  double step = radius_floor_ - l.rho;
  const double rho_lo = l.rho - l.f;
  if (rho_lo > 1e-9) {
    const double lip = 1.0 + lip_s_ + lip_theta_ / rho_lo;
    step = std::max(step, l.f / lip);
  }
  return std::max(step, kMinStep);
}

bool TubeScene::Intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double z_near,
                          double z_far, double s_guess, double time, Hit* hit) const {
  const double dir_len = dir.norm();
  double z0 = z_near;
  Local l0 = Locate(origin + z0 * dir, s_guess, time);
  if (!l0.valid || l0.f <= 0) return false;
  while (z0 < z_far) {
    const double z1 = std::min(z_far, z0 + ImplicitStep(l0) / dir_len);
    ++g_steps;
    Local l1 = Locate(origin + z1 * dir, l0.s, time);
    if (!l1.valid) return false;
    if (l1.f <= 0) {
      // Bracketed: F(z0) > 0 >= F(z1). Illinois regula falsi down to kRootTolerance.
      double a = z0, fa = l0.f, b = z1, fb = l1.f;
      double s_ref = l0.s;
      int side = 0;
      double z = b;
      Local lz = l1;
      for (int it = 0; it < 100 && (b - a) * dir_len > kRootTolerance; ++it) {
        z = (fa * b - fb * a) / (fa - fb);
        if (!(z > a && z < b)) z = 0.5 * (a + b);
        lz = Locate(origin + z * dir, s_ref, time);
        if (!lz.valid) return false;
        s_ref = lz.s;
        if (lz.f > 0) {
          a = z;
          fa = lz.f;
          if (side == 1) fb *= 0.5;
          side = 1;
        } else {
          b = z;
          fb = lz.f;
          if (side == -1) fa *= 0.5;
          side = -1;
        }
        if (std::abs(lz.f) < 1e-11) break;
      }
      hit->z = z;
      hit->point = origin + z * dir;
      hit->s = lz.s;
      hit->theta = std::atan2(lz.sin_th, lz.cos_th);
      return true;
    }
    z0 = z1;
    l0 = l1;
  }
  return false;
}

// ---------------------------------------------------------------------------------------------
// Texture. Coordinates are metres on a nominal cylinder: q = (s, R0 cos theta, R0 sin theta), so
// the pattern is seamless around the tube and attached to the surface. `footprint` (metres per
// pixel on the wall) fades out detail finer than a pixel to avoid aliasing sparkle.
// ---------------------------------------------------------------------------------------------
namespace {
// Weight of a feature of wavelength `lambda` seen with pixel footprint `fp`.
inline double DetailWeight(double lambda, double fp) {
  return Smoothstep(1.5 * fp, 4.0 * fp, lambda);
}
}  // namespace

Eigen::Vector3d TubeScene::Albedo(double s, double theta) const {
  return AlbedoFiltered(s, theta, 0.0);
}

Eigen::Vector3d TubeScene::AlbedoFiltered(double s, double theta, double fp) const {
  const double qx = s, qy = tex_radius_ * std::cos(theta), qz = tex_radius_ * std::sin(theta);
  // Base mucosa colour (linear RGB; about sRGB (205, 108, 96)).
  Eigen::Vector3d a(0.61, 0.15, 0.115);
  const double contrast = o_.texture_contrast;
  // Mottling: fBm with wavelengths 8 mm .. 0.5 mm, each octave faded by the footprint.
  double mottle = 0, norm = 0, amp = 1, lambda = 0.008;
  for (int i = 0; i < 5; ++i) {
    const double f = 1.0 / lambda;
    const double w = DetailWeight(lambda, fp);
    mottle += w * amp * tex_noise_(qx * f + 3.1 * i, qy * f - 7.7 * i, qz * f + 1.3 * i);
    norm += amp;
    amp *= 0.55;
    lambda *= 0.5;
  }
  mottle /= norm;
  a *= 1.0 + 1.6 * contrast * mottle;
  // Paler, slightly yellow patches (mucus, thinner vascular layer).
  const double pale = tex_noise_(qx / 0.02 + 40.0, qy / 0.02, qz / 0.02 - 40.0);
  const Eigen::Vector3d pale_colour(0.72, 0.30, 0.20);
  a += (pale_colour - a) * std::clamp(1.2 * contrast * pale, 0.0, 1.0);

  // Vessels: zero sets of domain-warped gradient noise are long branching curves.
  const double density = o_.vessel_density;
  if (o_.vessel_contrast > 0 && density > 0) {
    const double gate_n = vessel_noise_(qx / 0.03 + 91.0, qy / 0.03, qz / 0.03);
    const double t = 0.55 - 1.1 * density;
    const double gate = Smoothstep(t - 0.2, t + 0.2, gate_n);
    if (gate > 0) {
      const double wf = 1.0 / 0.012, warp = 0.003;
      const double wx = qx + warp * vessel_noise_(qx * wf, qy * wf, qz * wf + 17.0);
      const double wy = qy + warp * vessel_noise_(qx * wf + 33.0, qy * wf, qz * wf);
      const double wz = qz + warp * vessel_noise_(qx * wf, qy * wf + 51.0, qz * wf);
      double cover = 0;
      // (lattice wavelength, half width, strength): larger vessels and finer capillaries.
      const double layers[3][3] = {{0.010, 0.00035, 1.0}, {0.004, 0.00016, 0.7},
                                   {0.0018, 0.00008, 0.45}};
      for (int k = 0; k < 3; ++k) {
        const double lam = layers[k][0], half = layers[k][1];
        const double nv = vessel_noise_(wx / lam - 5.0 * k, wy / lam + 9.0 * k, wz / lam + 2.0 * k);
        // |n| / |grad n| with |grad n| ~ 1.8 per lattice unit: distance to the curve in metres.
        const double dist = std::abs(nv) * lam / 1.8;
        const double soft = std::max(fp, 0.35 * half);
        double c = std::clamp((half + 0.5 * soft - dist) / soft, 0.0, 1.0);
        c *= std::min(1.0, 2.0 * half / soft);  // thin lines fade rather than alias
        cover = std::max(cover, c * layers[k][2]);
      }
      const Eigen::Vector3d vessel_colour(0.25, 0.03, 0.05);
      a += (vessel_colour - a) * (o_.vessel_contrast * gate * cover);
    }
  }
  return a.cwiseMax(0.0).cwiseMin(1.0);
}

double TubeScene::Relief(double s, double theta, double fp) const {
  const double qx = s, qy = tex_radius_ * std::cos(theta), qz = tex_radius_ * std::sin(theta);
  double h = 0, amp = 1.0, lambda = 0.0015;
  for (int i = 0; i < 3; ++i) {
    const double f = 1.0 / lambda;
    h += DetailWeight(lambda, fp) * amp * lambda *
         relief_noise_(qx * f + 11.0 * i, qy * f, qz * f - 4.0 * i);
    amp *= 0.6;
    lambda *= 0.5;
  }
  return 0.15 * h;  // slopes of about 0.15-0.3 before bump_strength
}

}  // namespace bodyslam::sim
