#include "test_scene.h"

#include <cmath>
#include <opencv2/imgproc.hpp>

namespace bodyslam::testing {

io::Intrinsics SceneIntrinsics() {
  io::Intrinsics in;
  in.width = 320;
  in.height = 256;
  in.fx = in.fy = 180;
  in.cx = 0.5 * (in.width - 1);
  in.cy = 0.5 * (in.height - 1);
  return in;
}

TexturedSurface::TexturedSurface(uint64_t seed, bool textured) {
  constexpr int kSize = 1400;  // 140 mm at 0.1 mm per texel
  texture_ = cv::Mat(kSize, kSize, CV_32FC1, cv::Scalar(0.55));
  if (!textured) return;
  cv::RNG rng(seed);
  cv::Mat sum = cv::Mat::zeros(kSize, kSize, CV_32FC1);
  for (const double sigma : {2.0, 4.0, 9.0}) {
    cv::Mat noise(kSize, kSize, CV_32FC1), blurred;
    rng.fill(noise, cv::RNG::NORMAL, 0.0, 1.0);
    cv::GaussianBlur(noise, blurred, cv::Size(0, 0), sigma);
    cv::Scalar mean, stddev;
    cv::meanStdDev(blurred, mean, stddev);
    sum += blurred / stddev[0];
  }
  cv::Scalar mean, stddev;
  cv::meanStdDev(sum, mean, stddev);
  texture_ = 0.5 + 0.18 * (sum - mean[0]) / stddev[0];
  cv::max(texture_, 0.05, texture_);
  cv::min(texture_, 0.95, texture_);
}

double TexturedSurface::Height(double x, double y) const {
  constexpr double kPi = 3.14159265358979323846;
  return 0.040 + 0.004 * std::sin(2 * kPi * x / 0.030) * std::cos(2 * kPi * y / 0.036) +
         0.002 * std::sin(2 * kPi * (x + y) / 0.05);
}

SceneView TexturedSurface::Render(const geometry::Pose3& world_from_cam, const io::Intrinsics& in,
                                  double noise_sigma) const {
  SceneView view;
  view.depth = cv::Mat::zeros(in.height, in.width, CV_32FC1);
  cv::Mat map_x(in.height, in.width, CV_32FC1, cv::Scalar(-1)),
      map_y(in.height, in.width, CV_32FC1, cv::Scalar(-1));
  const Eigen::Matrix3d R = world_from_cam.linear();
  const Eigen::Vector3d c = world_from_cam.translation();
  const double half = 0.5 * texture_.cols;
  for (int v = 0; v < in.height; ++v) {
    for (int u = 0; u < in.width; ++u) {
      const Eigen::Vector3d d = R * Eigen::Vector3d((u - in.cx) / in.fx, (v - in.cy) / in.fy, 1);
      // g(lambda) = point_z - h(point_xy), negative in front of the surface; lambda = z-depth.
      const auto g = [&](double lambda) {
        const Eigen::Vector3d p = c + lambda * d;
        return p.z() - Height(p.x(), p.y());
      };
      double lo = 0.02, hi = lo;  // the surface is >= 34 mm away in every test view
      const double step = 1e-3;   // the surface is smooth (4 mm over 30 mm): no double crossing
      bool hit = false;
      for (; hi < 0.2; hi += step) {
        if (g(hi) >= 0) {
          hit = true;
          break;
        }
        lo = hi;
      }
      if (!hit) continue;
      for (int i = 0; i < 26; ++i) {
        const double mid = 0.5 * (lo + hi);
        (g(mid) < 0 ? lo : hi) = mid;
      }
      const double lambda = 0.5 * (lo + hi);
      const Eigen::Vector3d p = c + lambda * d;
      view.depth.at<float>(v, u) = static_cast<float>(lambda);
      map_x.at<float>(v, u) = static_cast<float>(p.x() / texel_m_ + half);
      map_y.at<float>(v, u) = static_cast<float>(p.y() / texel_m_ + half);
    }
  }
  cv::Mat albedo;
  cv::remap(texture_, albedo, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_CONSTANT, 0);
  cv::Mat gray = albedo * 255.0;
  if (noise_sigma > 0) {
    cv::Mat noise(gray.size(), CV_32FC1);
    cv::theRNG().fill(noise, cv::RNG::NORMAL, 0.0, noise_sigma);
    gray += noise;
  }
  // A pinkish tint: the three channels are scaled copies of the albedo.
  std::vector<cv::Mat> ch = {gray * 0.55, gray * 0.65, gray * 1.0};
  cv::Mat bgr_f;
  cv::merge(ch, bgr_f);
  bgr_f.convertTo(view.bgr, CV_8UC3);
  return view;
}

}  // namespace bodyslam::testing
