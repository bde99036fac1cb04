#include "bodyslam/slam/odometry/dense_alignment.h"

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <opencv2/core/utility.hpp>
#include <utility>

#include "bodyslam/core/error.h"
#include "bodyslam/geometry/rotation.h"

namespace bodyslam::slam {

void DenseAlignmentOptions::Visit(OptionVisitor& v) {
  v.Enum("terms", terms, kDenseTermsNames,
         "Residuals aligned: log intensity with the pair's exposure and light falloff "
         "estimated (photometric), the current depth against the predicted one (geometric), "
         "or both, each normalised by its own robust scale.");
  v.Field("levels", levels,
          "Pyramid levels, each half the size of the one before (1 = full size only).");
  v.Field("max_width", max_width,
          "Wider frames are halved until they are at most this wide before the pyramid is built.\n"
          "That is the alignment's finest level (the cost grows with the pixels; 1920x1080 video\n"
          "runs at 480x270).");
  v.Field("iterations", iterations, "Most Gauss-Newton iterations per level.");
  v.Field("min_overlap", min_overlap,
          "Fraction of the reference's depth pixels that must be seen in the current frame.\n"
          "Counted at the finest level; less: no measurement.");
  v.Field("keyframe_overlap", keyframe_overlap,
          "Tracking: the current frame becomes the reference once the overlap falls below this.\n"
          "Frame-to-keyframe tracking (ScaleEstimator): the reference for the frames after it;\n"
          "the coverage (DenseAlignment) falling below this fraction does the same.");
  v.Field("specular_threshold", specular_threshold,
          "Gray levels at or above this are highlights: no photometric residual (256 = off).\n"
          "Specular highlights move with the light.");
}

void DenseAlignmentOptions::Check() const {
  CHECK_OPTION_IN(levels, 1, 8);
  CHECK_OPTION_GE(iterations, 1);
  CHECK_OPTION_GE(max_width, 32);
  CheckOption(min_overlap > 0 && min_overlap < 1, "min_overlap", "must be in (0, 1)");
  CHECK_OPTION_IN(keyframe_overlap, min_overlap, 1);
  CHECK_OPTION_IN(specular_threshold, 1, 256);
}

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr double kHuber = 1.345;

// Central differences of a CV_32FC1 image; NaN where a neighbour is NaN or at the border.
void Gradient(const cv::Mat& img, cv::Mat& gx, cv::Mat& gy) {
  gx = cv::Mat(img.size(), CV_32FC1, cv::Scalar(kNaN));
  gy = cv::Mat(img.size(), CV_32FC1, cv::Scalar(kNaN));
  for (int y = 1; y + 1 < img.rows; ++y) {
    const float* up = img.ptr<float>(y - 1);
    const float* row = img.ptr<float>(y);
    const float* down = img.ptr<float>(y + 1);
    float* ox = gx.ptr<float>(y);
    float* oy = gy.ptr<float>(y);
    for (int x = 1; x + 1 < img.cols; ++x) {
      ox[x] = 0.5f * (row[x + 1] - row[x - 1]);  // NaN propagates
      oy[x] = 0.5f * (down[x] - up[x]);
    }
  }
}

// Depth gradient: Gradient(), and NaN where a neighbour is invalid (<= 0) or the step exceeds
// 10 % of the depth (an occluding edge, where the depth is not a smooth function of the pixel).
void DepthGradient(const cv::Mat& depth, cv::Mat& gx, cv::Mat& gy) {
  Gradient(depth, gx, gy);
  for (int y = 1; y + 1 < depth.rows; ++y) {
    const float* up = depth.ptr<float>(y - 1);
    const float* row = depth.ptr<float>(y);
    const float* down = depth.ptr<float>(y + 1);
    float* ox = gx.ptr<float>(y);
    float* oy = gy.ptr<float>(y);
    for (int x = 1; x + 1 < depth.cols; ++x) {
      const float z = row[x];
      const bool valid = z > 0 && row[x - 1] > 0 && row[x + 1] > 0 && up[x] > 0 && down[x] > 0;
      if (!valid || std::abs(ox[x]) > 0.1f * z || std::abs(oy[x]) > 0.1f * z) ox[x] = oy[x] = kNaN;
    }
  }
}

// 2x2 mean of the non-NaN values (NaN when none).
cv::Mat HalveImage(const cv::Mat& img) {
  cv::Mat out(img.rows / 2, img.cols / 2, CV_32FC1);
  for (int y = 0; y < out.rows; ++y) {
    const float* a = img.ptr<float>(2 * y);
    const float* b = img.ptr<float>(2 * y + 1);
    float* o = out.ptr<float>(y);
    for (int x = 0; x < out.cols; ++x) {
      float sum = 0;
      int n = 0;
      for (const float v : {a[2 * x], a[2 * x + 1], b[2 * x], b[2 * x + 1]})
        if (!std::isnan(v)) sum += v, ++n;
      o[x] = n > 0 ? sum / n : kNaN;
    }
  }
  return out;
}

// 2x2 mean of the depth where all four are valid and within 5 % of each other, else 0.
cv::Mat HalveDepth(const cv::Mat& depth) {
  cv::Mat out(depth.rows / 2, depth.cols / 2, CV_32FC1);
  for (int y = 0; y < out.rows; ++y) {
    const float* a = depth.ptr<float>(2 * y);
    const float* b = depth.ptr<float>(2 * y + 1);
    float* o = out.ptr<float>(y);
    for (int x = 0; x < out.cols; ++x) {
      const float v[4] = {a[2 * x], a[2 * x + 1], b[2 * x], b[2 * x + 1]};
      const float lo = std::min({v[0], v[1], v[2], v[3]});
      const float hi = std::max({v[0], v[1], v[2], v[3]});
      o[x] = lo > 0 && hi - lo <= 0.05f * lo ? 0.25f * (v[0] + v[1] + v[2] + v[3]) : 0.f;
    }
  }
  return out;
}

void FinishLevel(DensePyramid::Level& l) {
  l.width = l.log_gray.cols;
  l.height = l.log_gray.rows;
  Gradient(l.log_gray, l.gx, l.gy);
  if (l.depth.empty()) return;
  DepthGradient(l.depth, l.dzx, l.dzy);
  l.points = cv::Mat(l.depth.size(), CV_32FC4, cv::Scalar::all(0));
  for (int y = 0; y < l.height; ++y) {
    const float* z = l.depth.ptr<float>(y);
    cv::Vec4f* p = l.points.ptr<cv::Vec4f>(y);
    for (int x = 0; x < l.width; ++x) {
      if (!(z[x] > 0)) continue;
      const float px = static_cast<float>((x - l.cx) / l.fx) * z[x];
      const float py = static_cast<float>((y - l.cy) / l.fy) * z[x];
      p[x] = cv::Vec4f(px, py, z[x], 0.5f * std::log(px * px + py * py + z[x] * z[x]));
    }
  }
}

// Bilinear sample of a CV_32FC1 image at (u, v), 0 <= u < cols - 1, 0 <= v < rows - 1. NaN when
// any of the four neighbours is NaN (or, with zero_invalid, 0).
inline float Bilinear(const cv::Mat& img, double u, double v, bool zero_invalid = false) {
  const int x = static_cast<int>(u), y = static_cast<int>(v);
  const float fx = static_cast<float>(u - x), fy = static_cast<float>(v - y);
  const float* r0 = img.ptr<float>(y) + x;
  const float* r1 = img.ptr<float>(y + 1) + x;
  if (zero_invalid && !(r0[0] > 0 && r0[1] > 0 && r1[0] > 0 && r1[1] > 0)) return kNaN;
  return (1 - fy) * ((1 - fx) * r0[0] + fx * r0[1]) + fy * ((1 - fx) * r1[0] + fx * r1[1]);
}

inline double HuberWeight(double normalised) {
  const double a = std::abs(normalised);
  return a <= kHuber ? 1.0 : kHuber / a;
}

inline double HuberCost(double normalised) {
  const double a = std::abs(normalised);
  return a <= kHuber ? 0.5 * a * a : kHuber * (a - 0.5 * kHuber);
}

double RobustSigma(std::vector<double>& abs_residuals, double floor) {
  if (abs_residuals.empty()) return floor;
  const size_t mid = abs_residuals.size() / 2;
  std::nth_element(abs_residuals.begin(), abs_residuals.begin() + mid, abs_residuals.end());
  return std::max(floor, 1.4826 * abs_residuals[mid]);
}

using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat6 = Eigen::Matrix<double, 6, 6>;

// The photometric model's exposure and falloff (D1) and the terms' robust scales (D3): what one
// Gauss-Newton iteration holds fixed.
struct Model {
  double a = 0, b = 0;
  double sigma_i = 0, sigma_z = 0;
};

struct Evaluation {
  Mat6 H = Mat6::Zero();
  Vec6 g = Vec6::Zero();
  double cost = 0;  // mean robust cost per residual
  int correspondences = 0, inliers = 0, residuals = 0;
  // For the next model: photometric (d, s, weight) samples and absolute residuals.
  std::vector<double> abs_i, abs_z;
  double sw = 0, sws = 0, swss = 0, swd = 0, swsd = 0;  // weighted sums for (a, b)
};

class Aligner {
 public:
  Aligner(const DensePyramid::Level& ref, const DensePyramid::Level& cur, bool photometric,
          bool geometric)
      : ref_(ref),
        cur_(cur),
        photometric_(photometric),
        geometric_(geometric && !cur.depth.empty()) {}

  // Residuals at T under `model`; with `jacobian` the normal equations too; with `stats` the
  // samples for the next model. Rows in kChunks fixed blocks, in parallel, summed in block order
  // (the result does not depend on the thread count).
  void Evaluate(const geometry::Pose3& T, const Model& model, bool jacobian, bool stats,
                Evaluation& e) const {
    constexpr int kChunks = 8;
    std::array<Evaluation, kChunks> parts;
    cv::parallel_for_(cv::Range(0, kChunks), [&](const cv::Range& range) {
      for (int c = range.start; c < range.end; ++c)
        EvaluateRows(T, model, jacobian, stats, ref_.height * c / kChunks,
                     ref_.height * (c + 1) / kChunks, parts[c]);
    });
    e = Evaluation();
    double cost = 0;
    for (Evaluation& p : parts) {
      e.H += p.H;
      e.g += p.g;
      cost += p.cost;
      e.correspondences += p.correspondences;
      e.inliers += p.inliers;
      e.residuals += p.residuals;
      e.abs_i.insert(e.abs_i.end(), p.abs_i.begin(), p.abs_i.end());
      e.abs_z.insert(e.abs_z.end(), p.abs_z.begin(), p.abs_z.end());
      e.sw += p.sw, e.sws += p.sws, e.swss += p.swss, e.swd += p.swd, e.swsd += p.swsd;
    }
    e.cost = e.residuals > 0 ? cost / e.residuals : std::numeric_limits<double>::infinity();
  }

  // Rows [y0, y1) into e (e.cost: the sum of the robust costs).
  void EvaluateRows(const geometry::Pose3& T, const Model& model, bool jacobian, bool stats, int y0,
                    int y1, Evaluation& e) const {
    const Eigen::Matrix3d R = T.linear();
    const Eigen::Vector3d t = T.translation();
    const double umax = cur_.width - 1.001, vmax = cur_.height - 1.001;
    if (stats) {
      e.abs_i.reserve(static_cast<size_t>(y1 - y0) * ref_.width / 4 + 1);
      e.abs_z.reserve(static_cast<size_t>(y1 - y0) * ref_.width / 4 + 1);
    }
    double cost = 0;
    for (int y = y0; y < y1; ++y) {
      const float* zrow = ref_.depth.ptr<float>(y);
      const float* lrow = ref_.log_gray.ptr<float>(y);
      const cv::Vec4f* prow = ref_.points.ptr<cv::Vec4f>(y);
      for (int x = 0; x < ref_.width; ++x) {
        if (!(zrow[x] > 0)) continue;
        const cv::Vec4f& P = prow[x];  // X and log|X|
        const Eigen::Vector3d X(P[0], P[1], P[2]);
        const Eigen::Vector3d Y = R * X + t;
        if (Y.z() <= 1e-6) continue;
        const double iz = 1.0 / Y.z();
        const double u = cur_.fx * Y.x() * iz + cur_.cx, v = cur_.fy * Y.y() * iz + cur_.cy;
        if (!(u >= 0 && v >= 0 && u < umax && v < vmax)) continue;
        ++e.correspondences;
        // d(u, v)/dY.
        const double du[3] = {cur_.fx * iz, 0, -cur_.fx * Y.x() * iz * iz};
        const double dv[3] = {0, cur_.fy * iz, -cur_.fy * Y.y() * iz * iz};
        bool inlier = false;
        if (photometric_ && !std::isnan(lrow[x])) {
          const float lc = Bilinear(cur_.log_gray, u, v);
          const float lx = Bilinear(cur_.gx, u, v), ly = Bilinear(cur_.gy, u, v);
          if (!std::isnan(lc) && !std::isnan(lx) && !std::isnan(ly)) {
            const double s = P[3] - 0.5f * std::log(static_cast<float>(Y.squaredNorm()));
            const double d = lc - lrow[x];
            const double r = d - model.a - model.b * s;
            const double n = r / model.sigma_i;
            const double w = HuberWeight(n);
            cost += HuberCost(n);
            ++e.residuals;
            inlier = inlier || std::abs(n) <= kHuber;
            if (stats) {
              if (((x | y) & 1) == 0) e.abs_i.push_back(std::abs(r));
              e.sw += w, e.sws += w * s, e.swss += w * s * s, e.swd += w * d, e.swsd += w * s * d;
            }
            if (jacobian) {
              const double inv_y2 = 1.0 / Y.squaredNorm();
              Eigen::Vector3d dr_dY;
              for (int i = 0; i < 3; ++i)
                dr_dY(i) = lx * du[i] + ly * dv[i] + model.b * Y(i) * inv_y2;
              Accumulate(dr_dY, Y, r, w / (model.sigma_i * model.sigma_i), e);
            }
          }
        }
        if (geometric_) {
          const float zc = Bilinear(cur_.depth, u, v, /*zero_invalid=*/true);
          const float zx = Bilinear(cur_.dzx, u, v), zy = Bilinear(cur_.dzy, u, v);
          if (!std::isnan(zc) && !std::isnan(zx) && !std::isnan(zy)) {
            const double r = zc - Y.z();
            const double n = r / model.sigma_z;
            const double w = HuberWeight(n);
            cost += HuberCost(n);
            ++e.residuals;
            inlier = inlier || std::abs(n) <= kHuber;
            if (stats && ((x | y) & 1) == 0) e.abs_z.push_back(std::abs(r));
            if (jacobian) {
              Eigen::Vector3d dr_dY;
              for (int i = 0; i < 3; ++i) dr_dY(i) = zx * du[i] + zy * dv[i];
              dr_dY(2) -= 1.0;
              Accumulate(dr_dY, Y, r, w / (model.sigma_z * model.sigma_z), e);
            }
          }
        }
        if (inlier) ++e.inliers;
      }
    }
    e.cost = cost;
  }

  // The next model from the samples of an evaluation: (a, b) by weighted least squares (a small
  // ridge keeps b defined when the distances barely change), the scales by the median.
  static Model NextModel(Evaluation& e, const Model& previous, bool photometric, bool geometric) {
    Model m = previous;
    if (photometric && e.sw > 0) {
      const double ridge = 1e-4 * e.sw;
      const double det = e.sw * (e.swss + ridge) - e.sws * e.sws;
      if (det > 0) {
        m.a = ((e.swss + ridge) * e.swd - e.sws * e.swsd) / det;
        m.b = (e.sw * e.swsd - e.sws * e.swd) / det;
      }
      // The residuals were taken under the previous model; their scale is refreshed by the
      // caller's next evaluation, which is close enough for a Huber threshold.
      m.sigma_i = RobustSigma(e.abs_i, 1e-4);
    }
    if (geometric) m.sigma_z = RobustSigma(e.abs_z, 1e-7);
    return m;
  }

 private:
  static void Accumulate(const Eigen::Vector3d& dr_dY, const Eigen::Vector3d& Y, double r, double w,
                         Evaluation& e) {
    // dY/d(rho, phi) = [I, -[Y]x]: J = [dr_dY, Y x dr_dY].
    Vec6 J;
    J.head<3>() = dr_dY;
    J.tail<3>() = Y.cross(dr_dY);
    e.H.selfadjointView<Eigen::Upper>().rankUpdate(J, w);
    e.g += w * r * J;
  }

  const DensePyramid::Level& ref_;
  const DensePyramid::Level& cur_;
  bool photometric_, geometric_;
};

// Fraction of `from`'s depth pixels that land inside `to`'s image under to_from_from.
double SeenFraction(const DensePyramid::Level& from, const DensePyramid::Level& to,
                    const geometry::Pose3& to_from_from) {
  const Eigen::Matrix3d R = to_from_from.linear();
  const Eigen::Vector3d t = to_from_from.translation();
  int valid = 0, seen = 0;
  for (int y = 0; y < from.height; ++y) {
    const float* zrow = from.depth.ptr<float>(y);
    for (int x = 0; x < from.width; ++x) {
      const double z = zrow[x];
      if (!(z > 0)) continue;
      ++valid;
      const Eigen::Vector3d Y =
          R * Eigen::Vector3d((x - from.cx) / from.fx * z, (y - from.cy) / from.fy * z, z) + t;
      if (Y.z() <= 1e-6) continue;
      const double u = to.fx * Y.x() / Y.z() + to.cx, v = to.fy * Y.y() / Y.z() + to.cy;
      seen += u >= 0 && v >= 0 && u <= to.width - 1 && v <= to.height - 1;
    }
  }
  return valid > 0 ? static_cast<double>(seen) / valid : 0.0;
}

// Which residuals (D1, D2) to use: as options.terms says, the geometric one only where the
// current frame has depth.
std::pair<bool, bool> TermsOf(const DenseAlignmentOptions& options, const DensePyramid& cur) {
  return {options.terms != DenseTerms::kGeometric,
          options.terms != DenseTerms::kPhotometric && !cur.levels[0].depth.empty()};
}

geometry::Pose3 ApplyStep(const Vec6& d, const geometry::Pose3& T) {
  const Eigen::Matrix3d dR = geometry::ExpSO3(d.tail<3>());
  return geometry::MakePose(dR * T.linear(), dR * T.translation() + d.head<3>());
}

}  // namespace

DensePyramid BuildDensePyramid(const cv::Mat& gray8, const cv::Mat& depth_m,
                               const io::Intrinsics& intrinsics,
                               const DenseAlignmentOptions& options, double min_depth,
                               double max_depth) {
  if (gray8.type() != CV_8UC1) throw Error("BuildDensePyramid: the image must be CV_8UC1");
  if (!depth_m.empty() && (depth_m.type() != CV_32FC1 || depth_m.size() != gray8.size()))
    throw Error("BuildDensePyramid: the depth must be CV_32FC1 of the image's size");
  DensePyramid p;
  DensePyramid::Level l0;
  l0.fx = intrinsics.fx;
  l0.fy = intrinsics.fy;
  l0.cx = intrinsics.cx;
  l0.cy = intrinsics.cy;
  l0.log_gray = cv::Mat(gray8.size(), CV_32FC1);
  for (int y = 0; y < gray8.rows; ++y) {
    const uint8_t* g = gray8.ptr<uint8_t>(y);
    float* o = l0.log_gray.ptr<float>(y);
    for (int x = 0; x < gray8.cols; ++x)
      o[x] = g[x] >= options.specular_threshold ? kNaN : std::log1p(static_cast<float>(g[x]));
  }
  if (!depth_m.empty()) {
    l0.depth = cv::Mat(depth_m.size(), CV_32FC1);
    for (int y = 0; y < depth_m.rows; ++y) {
      const float* d = depth_m.ptr<float>(y);
      float* o = l0.depth.ptr<float>(y);
      for (int x = 0; x < depth_m.cols; ++x) {
        const bool ok = std::isfinite(d[x]) && d[x] > min_depth && d[x] < max_depth;
        o[x] = ok ? d[x] : 0.f;
      }
    }
  }
  // Frames wider than max_width are halved until they fit: the alignment's finest level.
  while (l0.log_gray.cols > options.max_width) {
    l0.fx *= 0.5;
    l0.fy *= 0.5;
    l0.cx = 0.5 * (l0.cx + 0.5) - 0.5;
    l0.cy = 0.5 * (l0.cy + 0.5) - 0.5;
    l0.log_gray = HalveImage(l0.log_gray);
    if (!l0.depth.empty()) l0.depth = HalveDepth(l0.depth);
  }
  if (!l0.depth.empty()) p.valid_depth_pixels = cv::countNonZero(l0.depth > 0);
  if (p.valid_depth_pixels > 0) {
    std::vector<float> valid;
    valid.reserve(p.valid_depth_pixels);
    for (int y = 0; y < l0.depth.rows; ++y)
      for (int x = 0; x < l0.depth.cols; ++x)
        if (l0.depth.at<float>(y, x) > 0) valid.push_back(l0.depth.at<float>(y, x));
    std::nth_element(valid.begin(), valid.begin() + valid.size() / 2, valid.end());
    p.median_depth = valid[valid.size() / 2];
  }
  FinishLevel(l0);
  p.levels.push_back(std::move(l0));
  while (static_cast<int>(p.levels.size()) < options.levels) {
    const DensePyramid::Level& f = p.levels.back();
    if (f.width < 16 || f.height < 16) break;
    DensePyramid::Level c;
    c.fx = 0.5 * f.fx;
    c.fy = 0.5 * f.fy;
    c.cx = 0.5 * (f.cx + 0.5) - 0.5;
    c.cy = 0.5 * (f.cy + 0.5) - 0.5;
    c.log_gray = HalveImage(f.log_gray);
    if (!f.depth.empty()) c.depth = HalveDepth(f.depth);
    FinishLevel(c);
    p.levels.push_back(std::move(c));
  }
  return p;
}

DenseAlignment AlignDense(const DensePyramid& ref, const DensePyramid& cur,
                          const geometry::Pose3& guess, const DenseAlignmentOptions& options) {
  DenseAlignment out;
  if (ref.levels.empty() || ref.levels[0].depth.empty() || ref.valid_depth_pixels == 0) {
    out.reason = "the reference frame has no usable depth";
    return out;
  }
  if (cur.levels.empty() || cur.levels[0].width != ref.levels[0].width ||
      cur.levels[0].height != ref.levels[0].height) {
    out.reason = "the frames differ in size";
    return out;
  }
  const auto [photometric, geometric] = TermsOf(options, cur);
  if (!photometric && !geometric) {
    out.reason = "geometric alignment needs the current frame's depth";
    return out;
  }
  const int levels = static_cast<int>(std::min(ref.levels.size(), cur.levels.size()));
  geometry::Pose3 T = guess;
  Model model;
  model.sigma_i = 0.05;  // first scales: replaced after the first evaluation of each level
  model.sigma_z = 1e-3;
  Evaluation e, trial;
  for (int level = levels - 1; level >= 0; --level) {
    const Aligner aligner(ref.levels[level], cur.levels[level], photometric, geometric);
    // The level's first model: from the residuals at the current pose (twice: the first pass's
    // scales give the Huber weights of the second's (a, b)).
    // (twice on the coarsest level, where the first scales are guesses; once below it, where
    // they come from the level above).
    for (int pass = level == levels - 1 ? 0 : 1; pass < 2; ++pass) {
      aligner.Evaluate(T, model, false, true, e);
      model = Aligner::NextModel(e, model, photometric, geometric);
    }
    // Converged: the step moves the points at the median depth by less than 0.01 pixel.
    const double f = ref.levels[level].fx, z = ref.median_depth;
    // With the samples (stats) too: on the finest level the evaluation at the final pose is the
    // result's, so it is not repeated.
    aligner.Evaluate(T, model, true, true, e);
    for (int it = 0; it < options.iterations && e.residuals >= 6; ++it) {
      Mat6 H = e.H.selfadjointView<Eigen::Upper>();
      H.diagonal() *= 1.0 + 1e-6;  // keeps an ill-conditioned direction from exploding
      Vec6 d = -Eigen::LDLT<Mat6>(H).solve(e.g);
      if (!d.allFinite()) break;
      bool accepted = false;
      for (int halving = 0; halving < 5; ++halving, d *= 0.5) {
        const geometry::Pose3 candidate = ApplyStep(d, T);
        aligner.Evaluate(candidate, model, true, true, trial);
        if (trial.cost <= e.cost) {
          T = candidate;
          std::swap(e, trial);
          accepted = true;
          break;
        }
      }
      ++out.iterations;
      if (!accepted || f * (d.tail<3>().norm() + d.head<3>().norm() / z) < 0.01) break;
    }
  }
  // Final statistics: e is the finest level's evaluation at T (the last accepted step's, or the
  // level's first), under the level's model.
  {
    const Mat6 H = e.H.selfadjointView<Eigen::Upper>();
    const Eigen::LDLT<Mat6> ldlt(H);
    if (ldlt.info() == Eigen::Success && ldlt.isPositive())
      out.covariance = ldlt.solve(Mat6::Identity());
  }
  model = Aligner::NextModel(e, model, photometric, geometric);
  out.cur_from_ref = geometry::Orthonormalize(T);
  out.correspondences = e.correspondences;
  out.inliers = e.inliers;
  out.overlap = static_cast<double>(e.correspondences) / ref.valid_depth_pixels;
  if (!cur.levels[0].depth.empty()) {
    const size_t half = std::min<size_t>(1, levels - 1);
    out.coverage =
        SeenFraction(cur.levels[half], ref.levels[half], geometry::InversePose(out.cur_from_ref));
  }
  out.photometric_sigma = photometric ? model.sigma_i : 0;
  out.depth_sigma_m = geometric ? model.sigma_z : 0;
  out.exposure_offset = model.a;
  out.falloff = model.b;
  if (!out.cur_from_ref.matrix().allFinite()) {
    out.reason = "dense alignment diverged (non-finite pose)";
    return out;
  }
  if (out.overlap < options.min_overlap) {
    out.reason = Str("dense alignment: only ", 100 * out.overlap,
                     "% of the reference's depth pixels are seen in the current frame (< ",
                     100 * options.min_overlap, "%, min_overlap)");
    return out;
  }
  out.ok = true;
  return out;
}

DensePoseCosts ComparePoses(const DensePyramid& ref, const DensePyramid& cur,
                            const geometry::Pose3& a_cur_from_ref,
                            const geometry::Pose3& b_cur_from_ref,
                            const DenseAlignmentOptions& options) {
  if (ref.levels.empty() || cur.levels.empty() || ref.levels[0].depth.empty())
    throw Error("ComparePoses: the reference frame needs depth");
  const auto [photometric, geometric] = TermsOf(options, cur);
  // Half resolution (when there is one): a quarter of the pixels, enough to tell poses apart
  // that differ by more than the noise.
  const size_t level = std::min<size_t>({1, ref.levels.size() - 1, cur.levels.size() - 1});
  const Aligner aligner(ref.levels[level], cur.levels[level], photometric, geometric);
  Model model;
  model.sigma_i = 0.05;
  model.sigma_z = 1e-3;
  Evaluation e;
  for (int pass = 0; pass < 2; ++pass) {
    aligner.Evaluate(a_cur_from_ref, model, false, true, e);
    model = Aligner::NextModel(e, model, photometric, geometric);
  }
  DensePoseCosts costs;
  aligner.Evaluate(a_cur_from_ref, model, false, false, e);
  costs.a = e.cost;
  aligner.Evaluate(b_cur_from_ref, model, false, false, e);
  costs.b = e.cost;
  return costs;
}

}  // namespace bodyslam::slam
