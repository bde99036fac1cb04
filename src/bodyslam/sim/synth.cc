#include "bodyslam/sim/synth.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <iomanip>
#include <limits>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <sstream>
#include <vector>

#include "bodyslam/core/error.h"
#include "bodyslam/core/file_util.h"
#include "bodyslam/core/log.h"
#include "bodyslam/core/timer.h"
#include "bodyslam/geometry/pose.h"
#include "bodyslam/geometry/rotation.h"
#include "bodyslam/io/image_io.h"
#include "bodyslam/io/ply.h"
#include "bodyslam/io/sequence.h"
#include "bodyslam/io/video.h"
#include "bodyslam/sim/noise.h"
#include "bodyslam/sim/render.h"
#include "bodyslam/sim/tube.h"

namespace bodyslam::sim {

void SynthOptions::Visit(bodyslam::OptionVisitor& v) {
  v.Field("frames", frames, "Number of frames to render.");
  v.Field("width", width, "Image width in pixels.");
  v.Field("height", height, "Image height in pixels.");
  v.Field("fx", fx, "Focal length in x, pixels.");
  v.Field("fy", fy, "Focal length in y, pixels.");
  v.Field("cx", cx, "Principal point x in pixels; negative = (width - 1) / 2.");
  v.Field("cy", cy, "Principal point y in pixels; negative = (height - 1) / 2.");
  v.Field("seed", seed, "Seed of the scene, the trajectory and the sensor noise.");
  v.Field("fps", fps, "Frame rate: timestamps are frame / fps; also the video's rate.");
  v.Field("speed", speed, "Camera motion along the centreline, metres per frame (1-4 mm typical).");
  v.Field("wobble_deg", wobble_deg, "Amplitude of the camera's slow rotation wobble, degrees.");
  v.Field("wobble_period", wobble_period, "Typical period of the rotation wobble, frames.");
  v.Field("wobble_roll", wobble_roll,
          "Amplitude of the roll about the view axis (the scope twisted), fraction of wobble_deg.");
  v.Field("camera_offset", camera_offset,
          "Camera's distance from the centreline, fraction of the local radius (0..0.5).");
  v.Enum("path", path, kSynthPathNames,
         "Camera path: forward, or back_and_forth (revisits for loop closure).\n"
         "forward: the camera advances speed metres per frame for the whole sequence.\n"
         "back_and_forth: it advances for the first half of the frames and withdraws along the\n"
         "same path for the second (looking forward all the time, like an endoscope pulled back),\n"
         "so frames k and frames - 1 - k are taken at the same place (up to the wobble, which\n"
         "follows the frame index); frame frames - 1 is back at frame 0's position.");
  v.Field(
      "curvature", curvature,
      "Largest curvature of the tube's centreline, 1/m (0 = straight; bend radius 1/curvature).");
  v.Field("bend_wavelength", bend_wavelength, "Typical wavelength of the centreline's bends, m.");
  v.Field("radius_min", radius_min, "Smallest lumen radius (before folds), m.");
  v.Field("radius_max", radius_max, "Largest lumen radius, m.");
  v.Field("radius_wavelength", radius_wavelength,
          "Typical length over which the radius varies, m.");
  v.Field("fold_amplitude", fold_amplitude,
          "Depth of the haustral folds, fraction of the radius (0 = no folds).");
  v.Field("fold_spacing", fold_spacing, "Distance between haustral folds, m.");
  v.Field("fold_sharpness", fold_sharpness,
          "Fold profile exponent (1..32): higher = thinner folds.");
  v.Field("triangularity", triangularity,
          "Triangular cross-section (the three taeniae), fraction of the radius.");
  v.Field("deformation_amplitude", deformation_amplitude,
          "Peristaltic wall motion, fraction of the radius (0 = rigid; mesh.ply is then t = 0).");
  v.Field("deformation_period", deformation_period, "Period of the wall motion, seconds.");
  v.Field("texture_contrast", texture_contrast,
          "Contrast of the mucosa mottling (0..1; 0 = flat colour).");
  v.Field("vessel_density", vessel_density, "Fraction of the wall showing vessels (0..1).");
  v.Field("vessel_contrast", vessel_contrast, "Darkness of the vessels (0..1).");
  v.Field("light_intensity", light_intensity,
          "Exposure: linear brightness of a white wall facing the camera at 10 mm.");
  v.Field("light_falloff", light_falloff,
          "Exponent of the light's distance falloff (2 = inverse square).");
  v.Field("specular_strength", specular_strength,
          "Weight of the Blinn-Phong highlights (wet mucosa).");
  v.Field("specular_shininess", specular_shininess,
          "Blinn-Phong exponent (sharpness of highlights).");
  v.Field("bump_strength", bump_strength,
          "Shading-only micro relief of the mucosa (0..1; breaks highlights into glints).");
  v.Field("vignetting", vignetting, "Brightness lost in the image corners (0..1).");
  v.Field("noise_sigma", noise_sigma, "Gaussian sensor noise, fraction of full scale.");
  v.Field(
      "gain_drift", gain_drift,
      "Slow light-gain drift: the gain varies as exp(+-gain_drift) (0 = constant light).\n"
      "The per-frame light gain (auto-exposure, the light's output) is a factor on the\n"
      "exposure, written to light_gain.txt: gain_k = exp(gain_drift * slow_k) * the product\n"
      "of the jumps before k, slow_k a seeded sum of sines in [-1, 1] with period gain_period.");
  v.Field("gain_period", gain_period, "Typical period of the gain drift, frames.");
  v.Field("gain_jumps", gain_jumps,
          "Auto-exposure-like jumps of the light gain (each a factor exp(+-gain_jump), 3 frames).\n"
          "Sign and frame of each jump are seeded; each is ramped over 3 frames.");
  v.Field("gain_jump", gain_jump, "Log size of each gain jump.");
  v.Field("gamma", gamma, "Display gamma of the 8-bit images.");
  v.Field("max_depth", max_depth,
          "Rays stop at this z-depth, m; beyond it depth is 0 (invalid) and the pixel black.");
  v.Field("depth_unit_m", depth_unit_m,
          "Metres per unit of the 16-bit depth PNGs (at 1e-5, 0.655 m fits 16 bits).");
  v.Field("mesh_resolution", mesh_resolution,
          "Vertex spacing of mesh.ply along and around the tube, m.");
  v.Field("video", video, "Also write rgb.mp4 (the rgb frames at fps).");
}

void SynthOptions::Check() const {
  CHECK_OPTION_GT(frames, 0);
  CHECK_OPTION_GT(width, 0);
  CHECK_OPTION_GT(height, 0);
  CHECK_OPTION_GT(fx, 0);
  CHECK_OPTION_GT(fy, 0);
  CheckOption(cx < 0 || cx <= width - 1, "cx", "must lie in the image (or be negative = centre)");
  CheckOption(cy < 0 || cy <= height - 1, "cy", "must lie in the image (or be negative = centre)");
  CHECK_OPTION_GT(fps, 0);
  CheckOption(speed > 0 && speed <= 0.05, "speed", "must be in (0, 0.05] m per frame");
  CheckOption(wobble_deg >= 0 && wobble_deg <= 30, "wobble_deg", "must be in [0, 30] degrees");
  CheckOption(wobble_period > 0, "wobble_period", "must be > 0 frames");
  CHECK_OPTION_IN(wobble_roll, 0, 2);
  CheckOption(camera_offset >= 0 && camera_offset < 0.5, "camera_offset", "must be in [0, 0.5)");
  CHECK_OPTION_GE(curvature, 0);
  CHECK_OPTION_GT(bend_wavelength, 0);
  CHECK_OPTION_GT(radius_min, 0);
  CHECK_OPTION_GE(radius_max, radius_min);
  CheckOption(
      curvature * radius_max <= 0.7, "curvature",
      Str("curvature * radius_max must be <= 0.7 (bends tighter than the tube is wide), got ",
          curvature * radius_max));
  CHECK_OPTION_GT(radius_wavelength, 0);
  CHECK_OPTION_IN(fold_amplitude, 0, 0.6);
  CHECK_OPTION_GT(fold_spacing, 0);
  CHECK_OPTION_IN(fold_sharpness, 1, 32);
  CHECK_OPTION_IN(triangularity, 0, 0.3);
  CHECK_OPTION_IN(deformation_amplitude, 0, 0.2);
  CheckOption(deformation_period > 0, "deformation_period", "must be > 0 seconds");
  // The camera must stay inside the narrowest lumen with a margin.
  const double narrowest = (1 - fold_amplitude) * (1 - triangularity) * (1 - deformation_amplitude);
  CheckOption(
      narrowest - camera_offset >= 0.25, "camera_offset",
      Str("camera_offset ", camera_offset, " leaves too little room in the narrowest lumen (",
          narrowest, " of the radius after folds, triangularity and deformation)"));
  CHECK_OPTION_IN(texture_contrast, 0, 1);
  CHECK_OPTION_IN(vessel_density, 0, 1);
  CHECK_OPTION_IN(vessel_contrast, 0, 1);
  CHECK_OPTION_GT(light_intensity, 0);
  CHECK_OPTION_IN(light_falloff, 0, 4);
  CHECK_OPTION_GE(specular_strength, 0);
  CHECK_OPTION_GE(specular_shininess, 1);
  CHECK_OPTION_IN(bump_strength, 0, 1);
  CHECK_OPTION_IN(vignetting, 0, 1);
  CHECK_OPTION_IN(noise_sigma, 0, 0.5);
  CHECK_OPTION_GT(gamma, 0);
  CHECK_OPTION_IN(gain_drift, 0, 1.5);
  CheckOption(gain_period > 0, "gain_period", "must be > 0 frames");
  CHECK_OPTION_IN(gain_jumps, 0, 100);
  CHECK_OPTION_IN(gain_jump, 0, 1.5);
  CHECK_OPTION_GT(depth_unit_m, 0);
  CHECK_OPTION_GT(max_depth, 0);
  CheckOption(max_depth <= 65535 * depth_unit_m, "max_depth",
              Str("must fit the 16-bit depth PNGs: <= 65535 * depth_unit_m = ",
                  65535 * depth_unit_m, " m"));
  CheckOption(mesh_resolution >= 1e-4 && mesh_resolution <= 0.01, "mesh_resolution",
              "must be in [0.0001, 0.01] m");
}

namespace {

constexpr double kPi = 3.14159265358979323846;
using geometry::kDegToRad;

// Removes frames (`NNNNNN.png`) a previous, longer render left in out/rgb and out/depth, so the
// folder never mixes two sequences.
void RemoveStaleFrames(const std::filesystem::path& out) {
  int removed = 0;
  for (const char* sub : {"rgb", "depth"}) {
    const std::filesystem::path dir = out / sub;
    std::error_code ec;
    if (!std::filesystem::is_directory(dir, ec)) continue;
    for (const auto& entry : std::filesystem::directory_iterator(dir)) {
      const std::string stem = entry.path().stem().string();
      if (entry.path().extension() == ".png" && stem.size() == 6 &&
          std::all_of(stem.begin(), stem.end(), [](char c) { return c >= '0' && c <= '9'; })) {
        std::filesystem::remove(entry.path());
        ++removed;
      }
    }
  }
  if (removed > 0) {
    log::Info("synth: removed ", removed, " frames of an earlier render in ", out.string());
  }
}

// s of the first camera: leaves room behind it so nothing visible lies outside the tables.
double FirstCameraS(const SynthOptions& o) { return 2.0 * o.radius_max + 0.005; }

// Distance travelled along the centreline at frame k, in frames of `speed` (SynthOptions::path).
double PathSteps(const SynthOptions& o, int k) {
  if (o.path == SynthPath::kBackAndForth) return std::min(k, o.frames - 1 - k);
  return k;
}

}  // namespace

std::vector<CameraState> MakeTrajectory(const TubeScene& scene, const SynthOptions& o) {
  SplitMix64 rng(MixSeed(static_cast<uint64_t>(o.seed), 2));
  struct Wave {
    double amplitude, k, phase;
  };
  auto make_waves = [&](int count, double period) {
    std::vector<Wave> waves;
    for (int i = 0; i < count; ++i) {
      Wave w{rng.Uniform(0.5, 1.0), 2.0 * kPi / (period * rng.Uniform(0.6, 1.6)),
             rng.Uniform(0, 2.0 * kPi)};
      waves.push_back(w);
    }
    return waves;
  };
  auto eval = [](const std::vector<Wave>& waves, double x) {
    double sum = 0, norm = 0;
    for (const Wave& w : waves) {
      sum += w.amplitude * std::sin(w.k * x + w.phase);
      norm += w.amplitude;
    }
    return sum / norm;
  };
  const auto wob_x = make_waves(3, o.wobble_period);
  const auto wob_y = make_waves(3, o.wobble_period);
  const auto wob_z = make_waves(2, 1.5 * o.wobble_period);
  const auto off_angle = make_waves(2, 0.15);  // metres of travel
  const auto off_mag = make_waves(2, 0.1);

  std::vector<CameraState> cams(o.frames);
  const double s0 = FirstCameraS(o);
  for (int k = 0; k < o.frames; ++k) {
    CameraState& cam = cams[k];
    cam.s = s0 + PathSteps(o, k) * o.speed;
    cam.time = k / o.fps;
    const TubeScene::CentreFrame f = scene.Frame(cam.s);
    const double psi = kPi * eval(off_angle, cam.s) + 0.7;
    const double mag =
        o.camera_offset * scene.BaseRadius(cam.s) * (0.6 + 0.4 * eval(off_mag, cam.s));
    const Eigen::Vector3d position = f.c + mag * (std::cos(psi) * f.n + std::sin(psi) * f.b);
    Eigen::Matrix3d track;
    track.col(0) = f.n;  // camera x
    track.col(1) = f.b;  // camera y (= t x n, so x cross y = t)
    track.col(2) = f.t;  // camera z: along the lumen
    const double a = o.wobble_deg * kDegToRad;
    const Eigen::Vector3d w(a * eval(wob_x, k), a * eval(wob_y, k),
                            o.wobble_roll * a * eval(wob_z, k));
    Eigen::Matrix3d wobble = Eigen::Matrix3d::Identity();
    if (w.norm() > 0) wobble = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
    cam.scene_from_cam = geometry::MakePose(track * wobble, position);
    const TubeScene::Local l = scene.Locate(position, cam.s, cam.time);
    if (!l.valid || l.f < 0.1 * o.radius_min) {
      throw Error(Str("sim: the camera of frame ", k,
                      " would be (nearly) outside the lumen; lower sim.camera_offset or "
                      "sim.fold_amplitude"));
    }
  }
  // The light gain, drawn after everything above so that the defaults render as before.
  if (o.gain_drift > 0) {
    const auto gain_waves = make_waves(3, o.gain_period);
    for (int k = 0; k < o.frames; ++k) cams[k].gain = std::exp(o.gain_drift * eval(gain_waves, k));
  }
  if (o.gain_jumps > 0 && o.frames > 4) {
    SplitMix64 jump_rng(MixSeed(static_cast<uint64_t>(o.seed), 7));
    constexpr int kRamp = 3;  // frames over which a jump takes effect
    for (int j = 0; j < o.gain_jumps; ++j) {
      const int at = static_cast<int>(jump_rng.Uniform(1, o.frames - kRamp));
      const double size = (jump_rng.Uniform(0, 1) < 0.5 ? -1 : 1) * o.gain_jump;
      for (int k = at; k < o.frames; ++k)
        cams[k].gain *= std::exp(size * std::min(1.0, (k - at + 1) / static_cast<double>(kRamp)));
    }
  }
  return cams;
}

namespace {

// Linear radiance seen through image point (u, v) (pixel units, may be fractional).
class Shader {
 public:
  Shader(const TubeScene& scene, const SynthOptions& o, const CameraState& cam)
      : scene_(scene),
        o_(o),
        cam_(cam),
        R_(cam.scene_from_cam.linear()),
        origin_(cam.scene_from_cam.translation()),
        cx_(o.ResolvedCx()),
        cy_(o.ResolvedCy()),
        tex_r_(0.5 * (o.radius_min + o.radius_max)) {}

  // Returns false (and black) when no wall lies within max_depth.
  bool Shade(double u, double v, Eigen::Vector3d* colour, TubeScene::Hit* hit) const {
    const Eigen::Vector3d dir = R_ * Eigen::Vector3d((u - cx_) / o_.fx, (v - cy_) / o_.fy, 1.0);
    *colour = Eigen::Vector3d::Zero();
    if (!scene_.Intersect(origin_, dir, kNear, o_.max_depth, cam_.s, cam_.time, hit)) return false;
    Eigen::Vector3d n = scene_.Normal(hit->s, hit->theta, cam_.time);
    const Eigen::Vector3d to_light = origin_ - hit->point;
    const double dist = to_light.norm();
    const Eigen::Vector3d l = to_light / dist;
    const double footprint = dist / (o_.fx * std::max(0.2, n.dot(l)));
    if (o_.bump_strength > 0) {
      const TubeScene::CentreFrame f = scene_.Frame(hit->s);
      const Eigen::Vector3d es = (f.t - f.t.dot(n) * n).normalized();
      const Eigen::Vector3d et = n.cross(es);
      const double dth = kBumpDelta / tex_r_;
      const double hs = (scene_.Relief(hit->s + kBumpDelta, hit->theta, footprint) -
                         scene_.Relief(hit->s - kBumpDelta, hit->theta, footprint)) /
                        (2 * kBumpDelta);
      const double ht = (scene_.Relief(hit->s, hit->theta + dth, footprint) -
                         scene_.Relief(hit->s, hit->theta - dth, footprint)) /
                        (2 * kBumpDelta);
      // The sign of et relative to increasing theta does not matter for random relief.
      n = (n - o_.bump_strength * (hs * es + ht * et)).normalized();
    }
    const double ndl = std::max(0.0, n.dot(l));
    const double irradiance =
        o_.light_intensity * std::pow(kReferenceDistance / dist, o_.light_falloff);
    const Eigen::Vector3d albedo = scene_.AlbedoFiltered(hit->s, hit->theta, footprint);
    // Light at the camera: the half vector is l itself.
    const double spec = o_.specular_strength * std::pow(ndl, o_.specular_shininess);
    *colour = irradiance * (albedo * ndl + spec * kSpecularColour);
    return true;
  }

 private:
  static constexpr double kNear = 1e-4;               // rays start 0.1 mm in front of the lens
  static constexpr double kReferenceDistance = 0.01;  // light_intensity is the brightness at 10 mm
  static constexpr double kBumpDelta = 1e-4;          // finite-difference step of the relief, m
  inline static const Eigen::Vector3d kSpecularColour{1.0, 0.96, 0.90};
  const TubeScene& scene_;
  const SynthOptions& o_;
  const CameraState& cam_;
  Eigen::Matrix3d R_;
  Eigen::Vector3d origin_;
  double cx_, cy_, tex_r_;
};

// A pixel is on a depth edge (a fold's silhouette, the end of the visible lumen) when a
// 4-neighbour's depth differs by more than this fraction, or only one of them has a wall.
constexpr double kEdgeDepthRatio = 0.1;

}  // namespace

RenderedFrame RenderFrame(const TubeScene& scene, const SynthOptions& o, const CameraState& cam,
                          uint64_t noise_seed) {
  const int W = o.width, H = o.height;
  const double cx = o.ResolvedCx(), cy = o.ResolvedCy();
  RenderedFrame out;
  out.bgr.create(H, W, CV_8UC3);
  out.depth.create(H, W, CV_32FC1);
  cv::Mat radiance(H, W, CV_32FC3);
  std::vector<double> row_smin(H, std::numeric_limits<double>::infinity());
  std::vector<double> row_smax(H, -std::numeric_limits<double>::infinity());
  const Shader shader(scene, o, cam);

  // Pass 1: one ray through each pixel centre gives the exact depth and the radiance.
  cv::parallel_for_(cv::Range(0, H), [&](const cv::Range& rows) {
    for (int v = rows.start; v < rows.end; ++v) {
      auto* rp = radiance.ptr<cv::Vec3f>(v);
      auto* dp = out.depth.ptr<float>(v);
      for (int u = 0; u < W; ++u) {
        Eigen::Vector3d colour;
        TubeScene::Hit hit;
        if (shader.Shade(u, v, &colour, &hit)) {
          dp[u] = static_cast<float>(hit.z);
          row_smin[v] = std::min(row_smin[v], hit.s);
          row_smax[v] = std::max(row_smax[v], hit.s);
        } else {
          dp[u] = 0.0f;
        }
        rp[u] = cv::Vec3f(colour.x(), colour.y(), colour.z());
      }
    }
  });

  // Pass 2: antialiasing of depth edges only. Their radiance is the mean of the centre and four
  // rotated-grid samples; depth keeps the centre ray's exact value.
  const cv::Mat depth_copy = out.depth.clone();
  auto is_edge = [&](int u, int v) {
    const float d = depth_copy.at<float>(v, u);
    const int du[4] = {1, -1, 0, 0}, dv[4] = {0, 0, 1, -1};
    for (int k = 0; k < 4; ++k) {
      const int uu = u + du[k], vv = v + dv[k];
      if (uu < 0 || vv < 0 || uu >= W || vv >= H) continue;
      const float e = depth_copy.at<float>(vv, uu);
      if ((d > 0) != (e > 0)) return true;
      if (d > 0 && std::abs(d - e) > kEdgeDepthRatio * std::min(d, e)) return true;
    }
    return false;
  };
  cv::parallel_for_(cv::Range(0, H), [&](const cv::Range& rows) {
    static constexpr double kOffsets[4][2] = {
        {0.125, 0.375}, {0.375, -0.125}, {-0.125, -0.375}, {-0.375, 0.125}};
    for (int v = rows.start; v < rows.end; ++v) {
      auto* rp = radiance.ptr<cv::Vec3f>(v);
      for (int u = 0; u < W; ++u) {
        if (!is_edge(u, v)) continue;
        Eigen::Vector3d sum(rp[u][0], rp[u][1], rp[u][2]);
        for (const auto& off : kOffsets) {
          Eigen::Vector3d colour;
          TubeScene::Hit hit;
          shader.Shade(u + off[0], v + off[1], &colour, &hit);
          sum += colour;
        }
        sum /= 5.0;
        rp[u] = cv::Vec3f(sum.x(), sum.y(), sum.z());
      }
    }
  });

  // Pass 3: vignetting, film-like exposure, gamma and sensor noise.
  const double corner2 = std::max(cx, W - 1 - cx) * std::max(cx, W - 1 - cx) +
                         std::max(cy, H - 1 - cy) * std::max(cy, H - 1 - cy);
  const double inv_gamma = 1.0 / o.gamma;
  constexpr double kWhitePoint = 1.5;  // linear radiance that maps to full scale
  const double shoulder_scale = 1.0 / (1.0 - std::exp(-kWhitePoint));
  cv::parallel_for_(cv::Range(0, H), [&](const cv::Range& rows) {
    for (int v = rows.start; v < rows.end; ++v) {
      SplitMix64 rng(MixSeed(noise_seed, static_cast<uint64_t>(v)));
      const auto* rp = radiance.ptr<cv::Vec3f>(v);
      auto* px = out.bgr.ptr<cv::Vec3b>(v);
      for (int u = 0; u < W; ++u) {
        const double r2 = ((u - cx) * (u - cx) + (v - cy) * (v - cy)) / corner2;
        const double vignette = std::max(0.0, 1.0 - o.vignetting * r2 * std::sqrt(r2));
        for (int c = 0; c < 3; ++c) {
          // A soft shoulder reaching white at kWhitePoint (saturated highlights as in real
          // endoscopy), then display gamma and noise.
          const double exposed =
              std::min(1.0, (1.0 - std::exp(-rp[u][c] * vignette * cam.gain)) * shoulder_scale);
          const double y =
              std::clamp(std::pow(exposed, inv_gamma) + o.noise_sigma * rng.Gaussian(), 0.0, 1.0);
          px[u][2 - c] = static_cast<uint8_t>(std::lround(255.0 * y));  // BGR
        }
      }
    }
  });
  for (int v = 0; v < H; ++v) {
    out.s_min = std::min(out.s_min, row_smin[v]);
    out.s_max = std::max(out.s_max, row_smax[v]);
  }
  return out;
}

io::Mesh BuildMesh(const TubeScene& scene, const SynthOptions& o, double s_lo, double s_hi,
                   const geometry::Pose3& world_from_scene) {
  const double res = o.mesh_resolution;
  s_lo = std::max(scene.s_min(), s_lo - 2 * res);
  s_hi = std::min(scene.s_max(), s_hi + 2 * res);
  const int ns = std::max(2, static_cast<int>(std::ceil((s_hi - s_lo) / res)) + 1);
  const double r_big = o.radius_max * (1 + o.triangularity);
  const int nt = std::max(16, static_cast<int>(std::ceil(2 * kPi * r_big / res)));
  io::Mesh mesh;
  mesh.vertices.resize(static_cast<size_t>(ns) * nt);
  mesh.normals.resize(mesh.vertices.size());
  mesh.colors.resize(mesh.vertices.size());
  const Eigen::Matrix3d Rw = world_from_scene.linear();
  const double inv_gamma = 1.0 / o.gamma;
  cv::parallel_for_(cv::Range(0, ns), [&](const cv::Range& range) {
    for (int i = range.start; i < range.end; ++i) {
      const double s = std::min(s_hi, s_lo + i * (s_hi - s_lo) / (ns - 1));
      for (int j = 0; j < nt; ++j) {
        const double th = 2 * kPi * j / nt;
        const size_t k = static_cast<size_t>(i) * nt + j;
        mesh.vertices[k] = (world_from_scene * scene.Point(s, th, 0.0)).cast<float>();
        mesh.normals[k] = (Rw * scene.Normal(s, th, 0.0)).cast<float>();
        const Eigen::Vector3d a = scene.AlbedoFiltered(s, th, res);
        for (int c = 0; c < 3; ++c) {
          mesh.colors[k][c] = static_cast<uint8_t>(std::lround(255.0 * std::pow(a[c], inv_gamma)));
        }
      }
    }
  });
  mesh.triangles.reserve(static_cast<size_t>(ns - 1) * nt * 2);
  for (int i = 0; i + 1 < ns; ++i) {
    for (int j = 0; j < nt; ++j) {
      const int a = i * nt + j, b = i * nt + (j + 1) % nt, c = (i + 1) * nt + j,
                d = (i + 1) * nt + (j + 1) % nt;
      mesh.triangles.emplace_back(a, c, d);
      mesh.triangles.emplace_back(a, d, b);
    }
  }
  // Wind the triangles so their geometric normals agree with the (inward) vertex normals.
  const Eigen::Vector3i& t0 = mesh.triangles.front();
  const Eigen::Vector3f face = (mesh.vertices[t0[1]] - mesh.vertices[t0[0]])
                                   .cross(mesh.vertices[t0[2]] - mesh.vertices[t0[0]]);
  if (face.dot(mesh.normals[t0[0]]) < 0) {
    for (auto& t : mesh.triangles) std::swap(t[1], t[2]);
  }
  return mesh;
}

SynthSummary RenderSynthetic(const SynthOptions& options, const std::filesystem::path& out) {
  options.Check();
  const SynthOptions& o = options;
  Stopwatch watch;
  EnsureDirectory(out);
  RemoveStaleFrames(out);
  if (!o.video && std::filesystem::exists(out / "rgb.mp4")) {
    log::Info("synth: removing the earlier render's ", (out / "rgb.mp4").string());
    std::filesystem::remove(out / "rgb.mp4");
  }
  const double length =
      FirstCameraS(o) + (o.frames - 1) * o.speed + 1.3 * o.max_depth + 3 * o.radius_max;
  const TubeScene scene(o, length);
  const std::vector<CameraState> cams = MakeTrajectory(scene, o);
  const geometry::Pose3 world_from_scene = geometry::InversePose(cams.front().scene_from_cam);

  io::Intrinsics intr;
  intr.width = o.width;
  intr.height = o.height;
  intr.fx = o.fx;
  intr.fy = o.fy;
  intr.cx = o.ResolvedCx();
  intr.cy = o.ResolvedCy();
  intr.depth_unit_m = o.depth_unit_m;
  intr.fps = o.fps;
  intr.num_frames = o.frames;
  io::SequenceWriter writer(out, intr);
  std::unique_ptr<io::VideoWriter> video;
  if (o.video) {
    video = std::make_unique<io::VideoWriter>(out / "rgb.mp4", o.fps, cv::Size(o.width, o.height));
  }

  SynthSummary summary;
  summary.out = out;
  summary.frames = o.frames;
  summary.min_depth_m = std::numeric_limits<double>::infinity();
  summary.max_depth_m = 0;
  double s_lo = std::numeric_limits<double>::infinity(), s_hi = -s_lo;
  int64_t invalid = 0;
  Eigen::Vector3d prev_position = Eigen::Vector3d::Zero();
  ProgressBar progress("synth", o.frames);
  for (int k = 0; k < o.frames; ++k) {
    const uint64_t noise_seed = MixSeed(static_cast<uint64_t>(o.seed), 3, static_cast<uint64_t>(k));
    RenderedFrame frame = RenderFrame(scene, o, cams[k], noise_seed);
    s_lo = std::min(s_lo, frame.s_min);
    s_hi = std::max(s_hi, frame.s_max);
    for (int v = 0; v < frame.depth.rows; ++v) {
      const float* d = frame.depth.ptr<float>(v);
      for (int u = 0; u < frame.depth.cols; ++u) {
        if (d[u] > 0) {
          summary.min_depth_m = std::min(summary.min_depth_m, static_cast<double>(d[u]));
          summary.max_depth_m = std::max(summary.max_depth_m, static_cast<double>(d[u]));
        } else {
          ++invalid;
        }
      }
    }
    geometry::Pose3 world_from_cam = geometry::Pose3::Identity();
    if (k > 0) {
      world_from_cam = world_from_scene * cams[k].scene_from_cam;
      summary.path_length_m += (world_from_cam.translation() - prev_position).norm();
    }
    prev_position = world_from_cam.translation();
    writer.Add(frame.bgr, frame.depth, k / o.fps, world_from_cam);
    if (video) video->Write(frame.bgr);
    progress.Update(k + 1);
  }
  progress.Finish();
  if (!(s_hi > s_lo)) {  // nothing hit at all (e.g. a tiny max_depth): mesh around the path
    s_lo = cams.front().s;
    s_hi = cams.back().s;
  }
  {
    // The per-frame light gain, in colon_eval's format.
    std::ostringstream gains;
    gains << "# index timestamp gain\n";
    for (int k = 0; k < o.frames; ++k)
      gains << k << " " << k / o.fps << " " << std::setprecision(9) << cams[k].gain << "\n";
    WriteFileAtomic(out / "light_gain.txt", gains.str());
  }
  const io::Mesh mesh = BuildMesh(scene, o, s_lo, s_hi, world_from_scene);
  io::WritePly(out / "mesh.ply", mesh);
  summary.mesh_vertices = static_cast<int>(mesh.vertices.size());
  summary.mesh_triangles = static_cast<int>(mesh.triangles.size());
  if (video) video->Close();
  writer.Finish();
  if (!std::isfinite(summary.min_depth_m)) summary.min_depth_m = 0;
  summary.invalid_fraction =
      static_cast<double>(invalid) / (static_cast<double>(o.frames) * o.width * o.height);
  summary.seconds = watch.Seconds();
  log::Info("synth: ", o.frames, " frames (", o.width, "x", o.height, ") in ", out.string(), ", ",
            summary.seconds, " s (", o.frames / summary.seconds, " frames/s); path ",
            summary.path_length_m, " m; depth ", summary.min_depth_m, "..", summary.max_depth_m,
            " m, ", 100.0 * summary.invalid_fraction, "% beyond max_depth; mesh ",
            summary.mesh_vertices, " vertices");
  return summary;
}

}  // namespace bodyslam::sim
