#include "bodyslam/sim/tube.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

#include "bodyslam/core/error.h"

namespace bodyslam::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kTwoPi = 2.0 * kPi;
// Smallest ray step (metres): sphere tracing slows down geometrically near the wall; a sign change
// is then bracketed and refined. Only wall features thinner than this along the ray can be missed.
constexpr double kMinStep = 2e-5;
// Largest part of an accelerated ray step not certified free of wall (see Intersect).
constexpr double kGapTolerance = 2e-4;
constexpr double kOverRelaxation = 1.6;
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

// Cubic Hermite interpolation of a scalar with derivatives (per metre) on a segment of length h.
inline double HermiteScalar(double u, double a, double da, double b, double db, double h) {
  const double u2 = u * u, u3 = u2 * u;
  return (2 * u3 - 3 * u2 + 1) * a + (-2 * u3 + 3 * u2) * b +
         h * ((u3 - 2 * u2 + u) * da + (u3 - u2) * db);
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
    auto r_base = [&](double x) {
      return o_.radius_min +
             (o_.radius_max - o_.radius_min) * (0.5 + 0.5 * EvalWaves(radius_waves, x));
    };
    // Folds at integer fold_phase; the jitter (<= 0.25 / (2 pi) of a period per radian) keeps
    // the phase monotonic.
    auto fold_phase = [&](double x) {
      return x / o_.fold_spacing + 0.25 * EvalWaves(fold_jitter, x);
    };
    constexpr double h = 1e-6;
    node.r_base = r_base(s);
    node.dr_base = (r_base(s + h) - r_base(s - h)) / (2 * h);
    node.fold_phase = fold_phase(s);
    node.dfold_phase = (fold_phase(s + h) - fold_phase(s - h)) / (2 * h);
    const double twist = 0.4 * EvalWaves(twist_waves, s);
    node.tri_cos = std::cos(3.0 * (tri_phase0 + twist));
    node.tri_sin = std::sin(3.0 * (tri_phase0 + twist));
    node.gap_cos = std::cos(3.0 * (gap_phase0 + twist));
    node.gap_sin = std::sin(3.0 * (gap_phase0 + twist));
  }
  // Rotation-minimising frame by double reflection (Wang et al. 2008).
  {
    const Eigen::Vector3d t0 = nodes_[0].t;
    Eigen::Vector3d ref =
        std::abs(t0.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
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

  // Sampled bounds of the radius and its derivatives, per node, for conservative ray steps.
  double max_rs = 0, max_rth = 0, max_r = 0, floor = 1e9;
  std::vector<double> node_rmin(n, 1e9), node_rs(n, 0.0);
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
        node_rmin[i] = std::min(node_rmin[i], r);
        max_r = std::max(max_r, r);
        const double lo = std::max(s - es, 0.0), hi = std::min(s + es, (n - 1) * ds_);
        node_rs[i] = std::max(node_rs[i],
                              std::abs(Radius(hi, ct, st, t) - Radius(lo, ct, st, t)) / (hi - lo));
        max_rth = std::max(max_rth, std::abs(Radius(s, std::cos(th + eth), std::sin(th + eth), t) -
                                             Radius(s, std::cos(th - eth), std::sin(th - eth), t)) /
                                        (2 * eth));
      }
    }
    floor = std::min(floor, node_rmin[i]);
    max_rs = std::max(max_rs, node_rs[i]);
  }
  // |grad s*| <= 1 / (1 - kappa rho) for rho up to the largest radius (with margin).
  s_reach_ = std::max(0.1, 1.0 - max_curvature_ * 1.2 * max_r);
  const double ds_dx = 1.0 / s_reach_;
  lip_theta_ = kLipschitzSafety * max_rth;
  // Between nodes the radius can dip below the sampled minimum by at most max_rs * ds / 2.
  radius_floor_ = 0.98 * (floor - max_rs * ds_);
  lip_s_ = kLipschitzSafety * max_rs * ds_dx;
  // Windowed versions: within +-kWindow[w] of a node (in s) the radius stays above
  // window_floor_[w][i] and |dr/ds| below window_lip_s_[w][i] / (safety * ds_dx).
  for (int w = 0; w < kWindows; ++w) {
    const int k = static_cast<int>(std::ceil(kWindow[w] / ds_)) + 1;
    window_floor_[w].assign(n, 0.0);
    window_lip_s_[w].assign(n, 0.0);
    for (int i = 0; i < n; ++i) {
      double mn = 1e9, mx = 0;
      for (int j = std::max(0, i - k); j <= std::min(n - 1, i + k); ++j) {
        mn = std::min(mn, node_rmin[j]);
        mx = std::max(mx, node_rs[j]);
      }
      window_floor_[w][i] = 0.98 * (mn - mx * ds_);
      window_lip_s_[w][i] = kLipschitzSafety * mx * ds_dx;
    }
  }
}

void TubeScene::Interp(double s, Eigen::Vector3d* c, Eigen::Vector3d* dc, Node* scalars) const {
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
  if (scalars) {
    const double w = u;
    scalars->n = (1 - w) * a.n + w * b.n;
    scalars->r_base = HermiteScalar(w, a.r_base, a.dr_base, b.r_base, b.dr_base, ds_);
    scalars->fold_phase =
        HermiteScalar(w, a.fold_phase, a.dfold_phase, b.fold_phase, b.dfold_phase, ds_);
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
  Interp(s, &f.c, &dc, &sc);
  f.t = dc.normalized();
  f.n = (sc.n - sc.n.dot(f.t) * f.t).normalized();
  f.b = f.t.cross(f.n);
  return f;
}

double TubeScene::RadiusFromScalars(const Node& nd, double s, double ct, double st,
                                    double time) const {
  // cos(3 theta), sin(3 theta) from cos/sin of theta.
  const double c3 = ct * (4 * ct * ct - 3), s3 = st * (3 - 4 * st * st);
  const double tri = c3 * nd.tri_cos + s3 * nd.tri_sin;  // cos(3 (theta - psi_tri))
  const double gap = c3 * nd.gap_cos + s3 * nd.gap_sin;  // cos(3 (theta - psi_gap))
  const double phase = nd.fold_phase - std::floor(nd.fold_phase);
  const double bump = IntPow(0.5 + 0.5 * std::cos(kTwoPi * phase), o_.fold_sharpness);
  // Folds fade out towards the three taeniae (crescent-shaped haustral folds).
  const double g = 0.5 + 0.5 * gap;
  const double fold_extent = 1.0 - 0.75 * g * g;
  double r =
      nd.r_base * (1.0 + o_.triangularity * tri) * (1.0 - o_.fold_amplitude * bump * fold_extent);
  if (o_.deformation_amplitude > 0) {
    r *= 1.0 + o_.deformation_amplitude * (0.75 + 0.25 * ct) *
                   std::sin(kTwoPi * (time / o_.deformation_period - s / kDeformWavelength));
  }
  return r;
}

double TubeScene::Radius(double s, double ct, double st, double time) const {
  Node sc;
  Interp(s, nullptr, nullptr, &sc);
  return RadiusFromScalars(sc, s, ct, st, time);
}

double TubeScene::BaseRadius(double s) const {
  Node sc;
  Interp(s, nullptr, nullptr, &sc);
  return sc.r_base;
}

Eigen::Vector3d TubeScene::Point(double s, double theta, double time) const {
  Eigen::Vector3d c, dc;
  Node sc;
  Interp(s, &c, &dc, &sc);
  const Eigen::Vector3d t = dc.normalized();
  const Eigen::Vector3d n = (sc.n - sc.n.dot(t) * t).normalized();
  const Eigen::Vector3d b = t.cross(n);
  const double ct = std::cos(theta), st = std::sin(theta);
  return c + RadiusFromScalars(sc, s, ct, st, time) * (ct * n + st * b);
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

double TubeScene::NextGuess(const Local& l, const Eigen::Vector3d& x) {
  const Eigen::Vector3d d = x - l.c;
  const double dc2 = l.dc.squaredNorm();
  double dg = -dc2 + d.dot(l.ddc);
  if (dg > -0.25 * dc2) dg = -dc2;  // as in Locate
  return l.s + std::clamp(-d.dot(l.dc) / dg, -0.01, 0.01);
}

TubeScene::Local TubeScene::Locate(const Eigen::Vector3d& x, double s_guess, double time) const {
  // Newton on g(s) = (x - c(s)) . c'(s) (zero at the closest centreline point), with the Hermite
  // segment evaluated inline: this is the renderer's innermost loop.
  Local l;
  const double lo = s_min(), hi = s_max();
  const int n_nodes = static_cast<int>(nodes_.size());
  double s = s_guess;
  Eigen::Vector3d c, dc, ddc;
  double step = 0;
  int i = 0;
  double u = 0;
  for (int it = 0; it < 30; ++it) {
    const double xi = (s - s0_) / ds_;
    i = std::clamp(static_cast<int>(std::floor(xi)), 0, n_nodes - 2);
    u = xi - i;
    const Node& a = nodes_[i];
    const Node& b = nodes_[i + 1];
    const double u2 = u * u, u3 = u2 * u;
    c = (2 * u3 - 3 * u2 + 1) * a.c + (-2 * u3 + 3 * u2) * b.c +
        ds_ * ((u3 - 2 * u2 + u) * a.t + (u3 - u2) * b.t);
    const double k6 = 6 * u2 - 6 * u;
    dc = (k6 * (a.c - b.c)) / ds_ + (3 * u2 - 4 * u + 1) * a.t + (3 * u2 - 2 * u) * b.t;
    ddc =
        ((12 * u - 6) * (a.c - b.c)) / (ds_ * ds_) + ((6 * u - 4) * a.t + (6 * u - 2) * b.t) / ds_;
    const Eigen::Vector3d d = x - c;
    const double g = d.dot(dc);
    const double dc2 = dc.squaredNorm();
    double dg = -dc2 + d.dot(ddc);
    if (dg > -0.25 * dc2) dg = -dc2;  // keep Newton pointed forward
    step = std::clamp(-g / dg, -0.01, 0.01);
    s += step;
    if (s < lo || s > hi) return l;  // left the tabulated tube
    // Newton converges quadratically: after a step below 1e-6 m the error is
    // ~|g''/2g'| step^2 < 1e-10 m (|g''/g'| is about the curvature, tens per metre).
    if (std::abs(step) < 1e-6) break;
  }
  // First-order update of c, c' to the final s (the error is O(step^2) < 1e-13 m).
  c += step * dc;
  dc += step * ddc;
  l.c = c;
  l.dc = dc;
  l.ddc = ddc;
  const double w = std::clamp((s - s0_) / ds_ - i, 0.0, 1.0);
  const Node& a = nodes_[i];
  const Node& b = nodes_[i + 1];
  Node sc;
  sc.n = (1 - w) * a.n + w * b.n;
  sc.r_base = HermiteScalar(w, a.r_base, a.dr_base, b.r_base, b.dr_base, ds_);
  sc.fold_phase = HermiteScalar(w, a.fold_phase, a.dfold_phase, b.fold_phase, b.dfold_phase, ds_);
  sc.tri_cos = (1 - w) * a.tri_cos + w * b.tri_cos;
  sc.tri_sin = (1 - w) * a.tri_sin + w * b.tri_sin;
  sc.gap_cos = (1 - w) * a.gap_cos + w * b.gap_cos;
  sc.gap_sin = (1 - w) * a.gap_sin + w * b.gap_sin;
  const Eigen::Vector3d t = dc.normalized();
  const Eigen::Vector3d nn = (sc.n - sc.n.dot(t) * t).normalized();
  const Eigen::Vector3d bb = t.cross(nn);
  const Eigen::Vector3d d = x - c;
  const double pa = d.dot(nn), pb = d.dot(bb);
  l.rho = std::sqrt(pa * pa + pb * pb);
  if (l.rho > 1e-15) {
    l.cos_th = pa / l.rho;
    l.sin_th = pb / l.rho;
  }
  l.s = s;
  l.f = RadiusFromScalars(sc, s, l.cos_th, l.sin_th, time) - l.rho;
  l.valid = true;
  return l;
}

double TubeScene::ImplicitStep(const Local& l) const {
  // Lower bounds on the distance from x to the wall, each valid on its own (the largest is used):
  // (1) Every wall point has rho >= floor and rho is 1-Lipschitz, so the distance is at least
  //     floor - rho. Windowed: wall points within d of x have |s - s*(x)| <= d / s_reach, so with
  //     the floor of a window of half-width W around s*(x) the bound is min(floor_W - rho,
  //     W s_reach).
  // (2) |F| / sup |grad F| over a ball of radius d: |grad F| <= 1 + |dr/ds| |grad s*| +
  //     |dr/dtheta| / rho with rho >= rho(x) - d in the ball, so any d <= g(d) = |F| / (1 +
  //     lip_s + lip_theta / (rho - d)) is safe; g is decreasing, hence min(d1, g(d1)) is safe for
  //     any d1 (here d1 = min(g(0), rho / 2, W s_reach)). Also windowed (lip_s of the window).
  // Valid inside the wall too (there bound (1) is negative and unused).
  const double f = std::abs(l.f);
  const int i =
      std::clamp(static_cast<int>((l.s - s0_) / ds_ + 0.5), 0, static_cast<int>(nodes_.size()) - 1);
  double best = radius_floor_ - l.rho;
  auto lipschitz_bound = [&](double lip_s, double cap) {
    const double a = 1.0 + lip_s;
    auto g = [&](double d) {
      const double rho_lo = l.rho - d;
      return rho_lo > 1e-12 ? f / (a + lip_theta_ / rho_lo) : 0.0;
    };
    const double d1 = std::min({g(0.0), 0.5 * l.rho, cap});
    return std::min(d1, g(d1));
  };
  best = std::max(best, lipschitz_bound(lip_s_, std::numeric_limits<double>::infinity()));
  for (int w = 0; w < kWindows; ++w) {
    const double cap = kWindow[w] * s_reach_;
    best = std::max(best, std::min(window_floor_[w][i] - l.rho, cap));
    best = std::max(best, lipschitz_bound(window_lip_s_[w][i], cap));
  }
  return best;
}

bool TubeScene::Intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double z_near,
                          double z_far, double s_guess, double time, Hit* hit) const {
  // Sphere tracing with certified steps, accelerated two ways: over-relaxation (a step of 1.6x the
  // certified clearance) and, when approaching the wall, a secant prediction of the crossing. An
  // accelerated step is kept only when the part of it not certified by the clearance balls at its
  // two ends is at most kGapTolerance; otherwise it is retried with the certified step. A wall
  // feature can therefore be missed only if it fits inside such a gap (a fold crest grazed by less
  // than a few micrometres).
  const double dir_len = dir.norm();
  double z0 = z_near;
  Local l0 = Locate(origin + z0 * dir, s_guess, time);
  if (!l0.valid || l0.f <= 0) return false;
  double r0 = ImplicitStep(l0);
  double z_prev = z0, f_prev = std::numeric_limits<double>::infinity();
  bool accelerate = true;
  while (z0 < z_far) {
    double step = r0;
    if (accelerate) {
      step = kOverRelaxation * r0;
      if (l0.f < f_prev && std::isfinite(f_prev)) {
        const double to_root = (z0 - z_prev) * dir_len * l0.f / (f_prev - l0.f);
        step = std::max(step, std::min(1.02 * to_root + 1e-6, r0 + kGapTolerance));
      }
    }
    step = std::max(step, kMinStep);
    const double z1 = std::min(z_far, z0 + step / dir_len);
    const Eigen::Vector3d x1 = origin + z1 * dir;
    const Local l1 = Locate(x1, NextGuess(l0, x1), time);
    if (!l1.valid) return false;
    const double r1 = ImplicitStep(l1);
    const double span = (z1 - z0) * dir_len;
    if (span > std::max(r0, kMinStep) && span - r0 - r1 > kGapTolerance) {
      accelerate = false;  // uncertified: retry from z0 with the certified step
      continue;
    }
    accelerate = true;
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
        // |grad F| >= 1 near the wall, so |F| < 1e-9 puts the point within 1e-9 m of it.
        if (std::abs(lz.f) < 1e-9) break;
      }
      hit->z = z;
      hit->point = origin + z * dir;
      hit->s = lz.s;
      hit->theta = std::atan2(lz.sin_th, lz.cos_th);
      return true;
    }
    z_prev = z0;
    f_prev = l0.f;
    z0 = z1;
    l0 = l1;
    r0 = r1;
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
  Eigen::Vector3d a(0.70, 0.18, 0.125);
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
      const double layers[3][3] = {
          {0.010, 0.00035, 1.0}, {0.004, 0.00016, 0.7}, {0.0018, 0.00008, 0.45}};
      for (int k = 0; k < 3; ++k) {
        const double lam = layers[k][0], half = layers[k][1];
        auto field = [&](double x, double y, double z) {
          return vessel_noise_(x / lam - 5.0 * k, y / lam + 9.0 * k, z / lam + 2.0 * k);
        };
        const double nv = field(wx, wy, wz);
        // Distance to the zero set ~ |n| / |grad n|, the gradient along the surface by finite
        // differences (s and the circumferential direction).
        const double h = 0.1 * lam;
        const double gs = (field(wx + h, wy, wz) - nv) / h;
        const double gt = (field(wx, wy - h * std::sin(theta), wz + h * std::cos(theta)) - nv) / h;
        const double grad = std::max(std::sqrt(gs * gs + gt * gt), 0.3 / lam);
        const double dist = std::abs(nv) / grad;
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
