// The colon-like tube of the synthetic renderer: geometry (parametric and implicit), exact ray
// casting and the mucosa texture. Internal to sim (used by synth.cc and the tests).
//
// Surface: P(s, theta, t) = c(s) + r(s, theta, t) (cos(theta) N(s) + sin(theta) B(s)), with c the
// centreline (a C1 cubic Hermite curve through nodes every kNodeSpacing metres, parametrised by
// arc length up to the interpolation error), T = c'/|c'|, and (N, B) a rotation-minimising frame
// orthonormalised against T. The same surface implicitly: for a point x, s*(x) is the solution of
// (x - c(s)) . T(s) = 0 near a guess (x's closest centreline point), (rho, theta) are x's polar
// coordinates in the normal plane at s*, and F(x) = r(s*, theta, t) - rho is > 0 inside the
// lumen, 0 on the wall. Points of P satisfy F = 0 exactly (up to the solver's 1e-10 m), so the
// parametric mesh and the ray-cast depth describe one surface. The scene frame is arbitrary;
// synth.cc re-expresses everything in the first camera's frame.
#pragma once

#include <Eigen/Core>
#include <array>
#include <vector>

#include "bodyslam/sim/noise.h"
#include "bodyslam/sim/synth.h"

namespace bodyslam::sim {

class TubeScene {
 public:
  // Builds the centreline and tables for arc lengths [0, length] (metres) from options.seed.
  // Throws ConfigError (key `curvature`) when the bends are too tight for radius_max.
  TubeScene(const SynthOptions& options, double length);

  struct CentreFrame {
    Eigen::Vector3d c, t, n, b;  // point, unit tangent, normal-plane axes (t = n x b)
  };
  CentreFrame Frame(double s) const;

  // Radius at (s, theta) given cos/sin of theta, at time t (seconds).
  double Radius(double s, double cos_th, double sin_th, double time) const;
  // Unperturbed mean radius at s (no folds, no cross-section shape).
  double BaseRadius(double s) const;
  Eigen::Vector3d Point(double s, double theta, double time) const;
  // Unit normal at P(s, theta, t), pointing into the lumen.
  Eigen::Vector3d Normal(double s, double theta, double time) const;

  // x's coordinates relative to the tube; valid = false when s* leaves [s_min, s_max].
  struct Local {
    bool valid = false;
    double s = 0, rho = 0, cos_th = 1, sin_th = 0;
    double f = 0;  // implicit value r - rho (> 0 inside)
    // The centreline at s (c, c', c''), for predicting s* of a nearby point (NextGuess).
    Eigen::Vector3d c = Eigen::Vector3d::Zero(), dc = Eigen::Vector3d::Zero(),
                    ddc = Eigen::Vector3d::Zero();
  };
  // One Newton step of the closest-point search for a point x near l's point, from l's
  // centreline data (no table lookup): a better start for Locate(x, ...) than l.s itself.
  static double NextGuess(const Local& l, const Eigen::Vector3d& x);
  // `s_guess` should be near x's closest centreline point (within ~the radius).
  Local Locate(const Eigen::Vector3d& x, double s_guess, double time) const;

  struct Hit {
    double z = 0;  // ray parameter: point = origin + z * dir
    double s = 0, theta = 0;
    Eigen::Vector3d point;
  };
  // First crossing of the wall along origin + z * dir for z in [z_near, z_far]; `dir` need not be
  // unit (with dir = R (x_n, y_n, 1), z is the z-depth). The origin must be inside the lumen.
  // s_guess: the origin's closest centreline point. Returns false when no wall is hit.
  bool Intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double z_near,
                 double z_far, double s_guess, double time, Hit* hit) const;

  // Linear RGB albedo of the mucosa at surface coordinates (s, theta), each in [0, 1].
  Eigen::Vector3d Albedo(double s, double theta) const;
  // The same, with detail finer than `footprint` (metres per pixel on the wall) faded out.
  Eigen::Vector3d AlbedoFiltered(double s, double theta, double footprint) const;
  // Shading-only relief height (metres) at (s, theta), for bump-mapped normals; detail finer than
  // `footprint` is faded out.
  double Relief(double s, double theta, double footprint) const;

  double s_min() const { return s0_; }
  double s_max() const { return s0_ + ds_ * (static_cast<double>(nodes_.size()) - 1); }
  double radius_floor() const { return radius_floor_; }  // smallest radius anywhere (t = 0)
  double max_curvature() const { return max_curvature_; }
  double lipschitz_s() const { return lip_s_; }
  double lipschitz_theta() const { return lip_theta_; }
  static constexpr double kNodeSpacing = 0.0005;
  static constexpr double kRootTolerance = 1e-7;  // metres along the ray

 private:
  struct Node {
    Eigen::Vector3d c, t, n;
    double r_base;                        // mean radius
    double fold_phase;                    // fold index coordinate: folds at integer values
    double dr_base = 0, dfold_phase = 0;  // their derivatives in s (cubic Hermite: C1 in s)
    double tri_cos, tri_sin;              // cos/sin of 3 * (orientation of the triangular section)
    double gap_cos, gap_sin;              // cos/sin of 3 * (orientation of the fold gaps)
  };
  // Interpolates the node tables at s (clamped to the range).
  void Interp(double s, Eigen::Vector3d* c, Eigen::Vector3d* dc, Node* scalars) const;
  double RadiusFromScalars(const Node& n, double s, double cos_th, double sin_th,
                           double time) const;
  double ImplicitStep(const Local& l) const;

  SynthOptions o_;
  double s0_ = 0, ds_ = kNodeSpacing;
  std::vector<Node> nodes_;
  double radius_floor_ = 0, max_curvature_ = 0;
  double lip_s_ = 1, lip_theta_ = 1;  // bounds of |dr/ds| |grad s*| and |dr/dtheta|
  double s_reach_ = 1;  // 1 / sup |grad s*|: a ball of radius d spans at most d / s_reach_ in s
  // Windowed bounds (half-widths kWindow, metres of arc length) for longer certified steps.
  static constexpr int kWindows = 4;
  static constexpr double kWindow[kWindows] = {0.002, 0.006, 0.02, 0.06};
  std::vector<double> window_floor_[kWindows], window_lip_s_[kWindows];
  double tex_radius_ = 0.0175;  // nominal radius that maps theta to metres for the texture
  GradientNoise3 tex_noise_, vessel_noise_, relief_noise_;
};

}  // namespace bodyslam::sim
