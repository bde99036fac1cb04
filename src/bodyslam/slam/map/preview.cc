#include "bodyslam/slam/map/preview.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "bodyslam/core/error.h"

namespace bodyslam::slam {

cv::Mat RenderPreview(const io::Mesh& mesh, const PreviewOptions& o) {
  if (o.width <= 0 || o.height < 0) throw Error("RenderPreview: image size must be positive");
  if (mesh.triangles.empty() || mesh.vertices.empty()) {
    return cv::Mat(o.height > 0 ? o.height : o.width * 3 / 4, o.width, CV_8UC3, o.background);
  }

  // Viewing frame from the PCA of the vertices.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& v : mesh.vertices) mean += v.cast<double>();
  mean /= double(mesh.vertices.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& v : mesh.vertices) {
    const Eigen::Vector3d d = v.cast<double>() - mean;
    cov += d * d.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);  // ascending eigenvalues
  const Eigen::Vector3d least = eig.eigenvectors().col(0), middle = eig.eigenvectors().col(1);
  const Eigen::Vector3d longest = eig.eigenvectors().col(2);
  const double el = o.elevation_deg * M_PI / 180.0;
  const Eigen::Vector3d forward = (std::cos(el) * least + std::sin(el) * middle).normalized();
  const Eigen::Vector3d right = (longest - longest.dot(forward) * forward).normalized();
  const Eigen::Vector3d down = forward.cross(right);

  // Project and fit.
  const size_t n = mesh.vertices.size();
  std::vector<Eigen::Vector3d> proj(n);
  Eigen::Vector2d lo(std::numeric_limits<double>::max(), std::numeric_limits<double>::max());
  Eigen::Vector2d hi = -lo;
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d d = mesh.vertices[i].cast<double>() - mean;
    proj[i] = Eigen::Vector3d(d.dot(right), d.dot(down), d.dot(forward));
    lo = lo.cwiseMin(proj[i].head<2>());
    hi = hi.cwiseMax(proj[i].head<2>());
  }
  const Eigen::Vector2d extent = (hi - lo).cwiseMax(1e-12);
  const int height = o.height > 0 ? o.height
                                  : std::clamp(int(std::lround(o.width * extent.y() / extent.x())),
                                               std::max(1, o.width / 4), o.width);
  cv::Mat image(height, o.width, CV_8UC3, o.background);
  const double scale = (1.0 - 2.0 * o.margin) * std::min(o.width / extent.x(), height / extent.y());
  const Eigen::Vector2d centre = 0.5 * (lo + hi);
  for (auto& p : proj) {
    p.x() = (p.x() - centre.x()) * scale + 0.5 * (o.width - 1);
    p.y() = (p.y() - centre.y()) * scale + 0.5 * (height - 1);
  }

  // Per-vertex shade (head light along -forward, two-sided) and colour.
  const bool has_normals = mesh.normals.size() == n;
  const bool has_colors = o.use_colors && mesh.colors.size() == n;
  std::vector<Eigen::Vector3f> vertex_bgr(n);
  std::vector<Eigen::Vector3f> face_normal_sum;
  if (!has_normals) {
    face_normal_sum.assign(n, Eigen::Vector3f::Zero());
    for (const auto& t : mesh.triangles) {
      const Eigen::Vector3f fn = (mesh.vertices[t[1]] - mesh.vertices[t[0]])
                                     .cross(mesh.vertices[t[2]] - mesh.vertices[t[0]]);
      for (int j = 0; j < 3; ++j) face_normal_sum[size_t(t[j])] += fn;
    }
  }
  float gain = 1.0f;
  if (has_colors && o.auto_exposure > 0) {
    std::vector<float> brightness(n);
    for (size_t i = 0; i < n; ++i) brightness[i] = mesh.colors[i].cast<float>().maxCoeff();
    std::nth_element(brightness.begin(), brightness.begin() + long(n / 2), brightness.end());
    const float median = brightness[n / 2];
    gain = median > 0 ? std::clamp(float(o.auto_exposure) / median, 1.0f, 8.0f) : 8.0f;
  }
  const Eigen::Vector3f light = forward.cast<float>();
  for (size_t i = 0; i < n; ++i) {
    Eigen::Vector3f nrm = has_normals ? mesh.normals[i] : face_normal_sum[i];
    const float len = nrm.norm();
    const float lambert = len > 0 ? std::abs(nrm.dot(light)) / len : 1.0f;
    const float shade = float(o.ambient) + (1.0f - float(o.ambient)) * lambert;
    const Eigen::Vector3f rgb = has_colors ? Eigen::Vector3f(gain * mesh.colors[i].cast<float>())
                                           : Eigen::Vector3f(200, 200, 200);
    vertex_bgr[i] = shade * Eigen::Vector3f(rgb[2], rgb[1], rgb[0]);
  }

  // Rasterise with a z-buffer (nearer = smaller depth along forward).
  cv::Mat zbuf(height, o.width, CV_32F, cv::Scalar(std::numeric_limits<float>::infinity()));
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d& a = proj[size_t(t[0])];
    const Eigen::Vector3d& b = proj[size_t(t[1])];
    const Eigen::Vector3d& c = proj[size_t(t[2])];
    const double area = (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
    if (std::abs(area) < 1e-12) continue;
    const int x0 = std::max(0, int(std::floor(std::min({a.x(), b.x(), c.x()}))));
    const int x1 = std::min(o.width - 1, int(std::ceil(std::max({a.x(), b.x(), c.x()}))));
    const int y0 = std::max(0, int(std::floor(std::min({a.y(), b.y(), c.y()}))));
    const int y1 = std::min(height - 1, int(std::ceil(std::max({a.y(), b.y(), c.y()}))));
    for (int y = y0; y <= y1; ++y) {
      float* zrow = zbuf.ptr<float>(y);
      cv::Vec3b* irow = image.ptr<cv::Vec3b>(y);
      for (int x = x0; x <= x1; ++x) {
        // Barycentric coordinates of the pixel centre.
        const double w0 = ((b.x() - x) * (c.y() - y) - (b.y() - y) * (c.x() - x)) / area;
        const double w1 = ((c.x() - x) * (a.y() - y) - (c.y() - y) * (a.x() - x)) / area;
        const double w2 = 1.0 - w0 - w1;
        if (w0 < 0 || w1 < 0 || w2 < 0) continue;
        const float z = float(w0 * a.z() + w1 * b.z() + w2 * c.z());
        if (z >= zrow[x]) continue;
        zrow[x] = z;
        const Eigen::Vector3f col = float(w0) * vertex_bgr[size_t(t[0])] +
                                    float(w1) * vertex_bgr[size_t(t[1])] +
                                    float(w2) * vertex_bgr[size_t(t[2])];
        irow[x] = cv::Vec3b(cv::saturate_cast<uint8_t>(col[0]), cv::saturate_cast<uint8_t>(col[1]),
                            cv::saturate_cast<uint8_t>(col[2]));
      }
    }
  }
  return image;
}

}  // namespace bodyslam::slam
