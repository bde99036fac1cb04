#include "bodyslam/slam/odometry/features.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <map>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "bodyslam/core/error.h"

namespace bodyslam::slam {

void FeatureOptions::Visit(OptionVisitor& v) {
  v.Field("max_features", max_features, "Keypoints kept per frame (strongest first).");
  v.Field("orb_fast_threshold", orb_fast_threshold,
          "ORB's FAST corner threshold (OpenCV default 20; endoscopy is low-contrast).");
  v.Field("orb_levels", orb_levels, "ORB pyramid levels.");
  v.Field("sift_contrast_threshold", sift_contrast_threshold,
          "SIFT's contrast threshold (OpenCV default 0.04).");
  v.Field("ratio_test", ratio_test,
          "Lowe's ratio test: best / second-best descriptor distance below this.");
  v.Field("clahe_clip_limit", clahe_clip_limit,
          "CLAHE clip limit of the image features are detected on (0 = off).\n"
          "Contrast-limited adaptive histogram equalisation (8x8 tiles) brings out the faint\n"
          "mucosa texture; the stored gray stays raw.");
  v.Field("specular_threshold", specular_threshold,
          "Gray level from which pixels count as specular highlights, masked for keypoints "
          "(256 = off).\n"
          "The mask covers 4 px around them too; highlights move with the light, not with the\n"
          "surface.");
  v.Field("subpixel", subpixel,
          "Refine ORB keypoints to sub-pixel positions (cv::cornerSubPix, 5x5 window).\n"
          "On the detection image: ORB places keypoints of pyramid level l on a 1.2^l pixel grid.");
  v.Field("max_depth_discontinuity", max_depth_discontinuity,
          "Keypoint depth usable when the 3x3 depth spread / depth is at most this.\n"
          "Every pixel of the 3x3 neighbourhood must be valid and (max - min) / centre <= this;\n"
          "rejects points on occluding edges.");
}

void FeatureOptions::Check() const {
  CHECK_OPTION_GE(max_features, 8);
  CHECK_OPTION_IN(orb_fast_threshold, 1, 255);
  CHECK_OPTION_IN(orb_levels, 1, 16);
  CHECK_OPTION_GT(sift_contrast_threshold, 0);
  CheckOption(ratio_test > 0 && ratio_test <= 1, "ratio_test", "must be in (0, 1]");
  CheckOption(clahe_clip_limit >= 0, "clahe_clip_limit", "must be >= 0 (0 = off)");
  CheckOption(specular_threshold >= 1 && specular_threshold <= 256, "specular_threshold",
              "must be in [1, 256] (256 = off)");
  CHECK_OPTION_GT(max_depth_discontinuity, 0);
}

double LocalContrast(const cv::Mat& gray, const cv::Mat& mask) {
  if (gray.type() != CV_8UC1) throw Error("LocalContrast: gray must be CV_8UC1");
  if (!mask.empty() && (mask.type() != CV_8UC1 || mask.size() != gray.size()))
    throw Error("LocalContrast: mask must be CV_8UC1 of the image size");
  // std(gray - box9x9(gray)) in exact integer arithmetic: with S the 9x9 sum (borders reflected
  // as cv::BORDER_REFLECT), 81 * (gray - box) = 81 * gray - S is an integer, so the mean and
  // the variance come from int64 sums. (The float version through cv::blur costs ~10x more.)
  constexpr int kHalf = 4, kArea = 81;
  cv::Mat padded, integral;
  cv::copyMakeBorder(gray, padded, kHalf, kHalf, kHalf, kHalf, cv::BORDER_REFLECT);
  cv::integral(padded, integral, CV_32S);
  const int W = gray.cols, H = gray.rows;
  int64_t sum = 0, count = 0;
  __int128 sum_sq = 0;
  for (int v = 0; v < H; ++v) {
    const int* top = integral.ptr<int>(v);
    const int* bottom = integral.ptr<int>(v + 2 * kHalf + 1);
    const uchar* g = gray.ptr<uchar>(v);
    const uchar* m = mask.empty() ? nullptr : mask.ptr<uchar>(v);
    int64_t row_sum = 0, row_sq = 0;
    for (int u = 0; u < W; ++u) {
      if (m && !m[u]) continue;
      const int box = bottom[u + 2 * kHalf + 1] - bottom[u] - top[u + 2 * kHalf + 1] + top[u];
      const int64_t d = int64_t{kArea} * g[u] - box;
      row_sum += d;
      row_sq += d * d;
      ++count;
    }
    sum += row_sum;
    sum_sq += row_sq;
  }
  if (count == 0) return 0.0;
  const double n = static_cast<double>(count);
  const double mean = static_cast<double>(sum) / n;
  const double var = std::max(0.0, static_cast<double>(sum_sq) / n - mean * mean);
  return std::sqrt(var) / kArea;
}

FeatureExtractor::FeatureExtractor(FeatureType type, const FeatureOptions& options,
                                   const io::Intrinsics& intrinsics)
    : type_(type), options_(options), intrinsics_(intrinsics) {
  options_.Check();
  if (type_ == FeatureType::kOrb) {
    detector_ = cv::ORB::create(options_.max_features, 1.2f, options_.orb_levels, 31, 0, 2,
                                cv::ORB::HARRIS_SCORE, 31, options_.orb_fast_threshold);
  } else {
    detector_ = cv::SIFT::create(options_.max_features, 3, options_.sift_contrast_threshold);
  }
}

int FeatureExtractor::norm_type() const {
  return type_ == FeatureType::kOrb ? cv::NORM_HAMMING : cv::NORM_L2;
}

namespace {

cv::Mat ToGray(const cv::Mat& image) {
  if (image.empty()) throw Error("FeatureExtractor: empty image");
  cv::Mat gray;
  if (image.type() == CV_8UC3)
    cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  else if (image.type() == CV_8UC1)
    gray = image;
  else
    throw Error(Str("FeatureExtractor: image must be CV_8UC3 or CV_8UC1, got type ", image.type()));
  return gray;
}

}  // namespace

PreparedFrame FeatureExtractor::Prepare(const cv::Mat& image, const cv::Mat& depth_m,
                                        double min_depth, double max_depth,
                                        bool keep_images) const {
  PreparedFrame frame;
  frame.gray = ToGray(image);
  cv::Mat valid = cv::Mat::zeros(frame.gray.size(), CV_8UC1);
  if (!depth_m.empty()) {
    if (depth_m.type() != CV_32FC1 || depth_m.size() != frame.gray.size())
      throw Error(Str("FeatureExtractor: depth must be CV_32FC1 of the image size ",
                      frame.gray.cols, "x", frame.gray.rows));
    frame.depth = depth_m;
    // NaN compares false on both sides, so it is invalid too.
    valid = (depth_m > min_depth) & (depth_m < max_depth);
    frame.valid_depth_fraction =
        static_cast<double>(cv::countNonZero(valid)) / static_cast<double>(valid.total());
  }
  // Contrast where the depth is usable (the part of the image that can be measured), or over
  // the whole image when no pixel is.
  frame.texture = LocalContrast(frame.gray, cv::countNonZero(valid) > 0 ? valid : cv::Mat());
  cv::Mat detect_on = frame.gray;
  if (options_.clahe_clip_limit > 0) {
    cv::createCLAHE(options_.clahe_clip_limit, cv::Size(8, 8))->apply(frame.gray, detect_on);
  }
  cv::Mat detect_mask;
  if (options_.specular_threshold <= 255) {
    cv::Mat specular = frame.gray >= options_.specular_threshold;
    if (cv::countNonZero(specular) > 0) {
      constexpr int kMargin = 4;  // pixels around a highlight
      cv::dilate(
          specular, specular,
          cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * kMargin + 1, 2 * kMargin + 1)));
      detect_mask = specular == 0;
    }
  }
  detector_->detectAndCompute(detect_on, detect_mask, frame.keypoints, frame.descriptors);
  if (options_.subpixel && type_ == FeatureType::kOrb && !frame.keypoints.empty()) {
    // One window per pyramid level, scaled with it (half-size 2 px at level 0).
    std::map<int, std::vector<size_t>> by_octave;
    for (size_t i = 0; i < frame.keypoints.size(); ++i)
      by_octave[frame.keypoints[i].octave].push_back(i);
    for (const auto& [octave, idx] : by_octave) {
      const double level_scale = std::pow(1.2, octave);
      const int half = std::max(2, static_cast<int>(std::lround(2 * level_scale)));
      std::vector<cv::Point2f> pts;
      for (size_t i : idx) pts.push_back(frame.keypoints[i].pt);
      // cornerSubPix refines each point on its own: chunks in parallel give the same points.
      constexpr int kChunk = 64;
      const int chunks = static_cast<int>((pts.size() + kChunk - 1) / kChunk);
      cv::parallel_for_(cv::Range(0, chunks), [&](const cv::Range& range) {
        for (int c = range.start; c < range.end; ++c) {
          const size_t begin = static_cast<size_t>(c) * kChunk;
          const size_t end = std::min(pts.size(), begin + kChunk);
          std::vector<cv::Point2f> part(pts.begin() + begin, pts.begin() + end);
          cv::cornerSubPix(
              detect_on, part, cv::Size(half, half), cv::Size(-1, -1),
              cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 20, 0.01));
          std::copy(part.begin(), part.end(), pts.begin() + begin);
        }
      });
      for (size_t k = 0; k < idx.size(); ++k) {
        // Keep a refinement that stays within the level's grid cell (a corner, not an edge drift).
        const cv::Point2f d = pts[k] - frame.keypoints[idx[k]].pt;
        if (d.dot(d) <= level_scale * level_scale) frame.keypoints[idx[k]].pt = pts[k];
      }
    }
  }
  const float nan = std::numeric_limits<float>::quiet_NaN();
  frame.points_in_cam.assign(frame.keypoints.size(), cv::Point3f(nan, nan, nan));
  if (depth_m.empty() || frame.keypoints.empty()) {
    if (!keep_images) frame.gray.release(), frame.depth.release();
    return frame;
  }
  // Normalised image coordinates of every keypoint (undistorted when the intrinsics have
  // distortion coefficients).
  std::vector<cv::Point2f> pixels, normalized;
  for (const auto& kp : frame.keypoints) pixels.push_back(kp.pt);
  if (intrinsics_.distortion.empty()) {
    for (const auto& p : pixels)
      normalized.emplace_back((p.x - intrinsics_.cx) / intrinsics_.fx,
                              (p.y - intrinsics_.cy) / intrinsics_.fy);
  } else {
    const cv::Matx33d K(intrinsics_.fx, 0, intrinsics_.cx, 0, intrinsics_.fy, intrinsics_.cy, 0, 0,
                        1);
    cv::undistortPoints(pixels, normalized, K, intrinsics_.distortion);
  }
  const int W = depth_m.cols, H = depth_m.rows;
  for (size_t i = 0; i < pixels.size(); ++i) {
    const int u = static_cast<int>(std::lround(pixels[i].x));
    const int v = static_cast<int>(std::lround(pixels[i].y));
    if (u < 1 || v < 1 || u >= W - 1 || v >= H - 1) continue;
    float lo = std::numeric_limits<float>::max(), hi = 0;
    bool ok = true;
    for (int dv = -1; dv <= 1 && ok; ++dv)
      for (int du = -1; du <= 1; ++du) {
        const float d = depth_m.at<float>(v + dv, u + du);
        if (!(d > min_depth && d < max_depth)) {
          ok = false;
          break;
        }
        lo = std::min(lo, d);
        hi = std::max(hi, d);
      }
    const float z = depth_m.at<float>(v, u);
    if (!ok || (hi - lo) > options_.max_depth_discontinuity * z) continue;
    frame.points_in_cam[i] = cv::Point3f(normalized[i].x * z, normalized[i].y * z, z);
    ++frame.points_with_depth;
  }
  if (!keep_images) frame.gray.release(), frame.depth.release();
  return frame;
}

namespace {

using Knn2 = std::array<std::pair<int, int>, 2>;  // (distance, train row) of the two nearest

// The k = 2 nearest train rows (Hamming distance) of query rows [begin, end), with cv::BFMatcher's
// tie rule (batchDistance: a candidate displaces a kept one only when strictly closer, so among
// equal distances the lower train row comes first). Inlined into the two entry points below so
// that one of them compiles __builtin_popcountll to the popcnt instruction.
__attribute__((always_inline)) inline void HammingKnn2(const cv::Mat& query, const cv::Mat& train,
                                                       int begin, int end,
                                                       std::vector<Knn2>& best) {
  const int bytes = query.cols;
  for (int q = begin; q < end; ++q) {
    const uchar* a = query.ptr<uchar>(q);
    int d0 = std::numeric_limits<int>::max(), d1 = d0, i0 = -1, i1 = -1;
    for (int t = 0; t < train.rows; ++t) {
      const uchar* b = train.ptr<uchar>(t);
      int d = 0, i = 0;
      for (; i + 8 <= bytes; i += 8) {
        uint64_t x, y;
        std::memcpy(&x, a + i, 8);
        std::memcpy(&y, b + i, 8);
        d += __builtin_popcountll(x ^ y);
      }
      for (; i < bytes; ++i) d += __builtin_popcount(static_cast<unsigned>(a[i] ^ b[i]));
      if (d < d1) {
        if (d < d0) {
          d1 = d0, i1 = i0;
          d0 = d, i0 = t;
        } else {
          d1 = d, i1 = t;
        }
      }
    }
    best[q] = {std::make_pair(d0, i0), std::make_pair(d1, i1)};
  }
}

void HammingKnn2Generic(const cv::Mat& query, const cv::Mat& train, int begin, int end,
                        std::vector<Knn2>& best) {
  HammingKnn2(query, train, begin, end, best);
}

__attribute__((target("popcnt"))) void HammingKnn2Popcnt(const cv::Mat& query, const cv::Mat& train,
                                                         int begin, int end,
                                                         std::vector<Knn2>& best) {
  HammingKnn2(query, train, begin, end, best);
}

}  // namespace

std::vector<cv::DMatch> MatchDescriptors(const cv::Mat& query, const cv::Mat& train, int norm_type,
                                         double ratio) {
  std::vector<cv::DMatch> good;
  if (query.rows < 2 || train.rows < 2) return good;
  if (norm_type == cv::NORM_HAMMING && query.type() == CV_8UC1 && train.type() == CV_8UC1 &&
      query.cols == train.cols && query.isContinuous() && train.isContinuous()) {
    // ORB: our own brute force (what cv::BFMatcher computes, without its per-pair call and
    // tracing overhead), in parallel over query rows. Same matches as BFMatcher, tie rule included
    // (features test).
    static const bool popcnt = __builtin_cpu_supports("popcnt");
    std::vector<Knn2> best(query.rows);
    constexpr int kRows = 64;
    const int chunks = (query.rows + kRows - 1) / kRows;
    cv::parallel_for_(cv::Range(0, chunks), [&](const cv::Range& range) {
      const int begin = range.start * kRows, end = std::min(query.rows, range.end * kRows);
      if (popcnt)
        HammingKnn2Popcnt(query, train, begin, end, best);
      else
        HammingKnn2Generic(query, train, begin, end, best);
    });
    for (int q = 0; q < query.rows; ++q) {
      const auto& [first, second] = best[q];
      if (second.second < 0) continue;
      const float d0 = static_cast<float>(first.first), d1 = static_cast<float>(second.first);
      if (d0 < ratio * d1) good.emplace_back(q, first.second, 0, d0);
    }
    return good;
  }
  cv::BFMatcher matcher(norm_type);
  std::vector<std::vector<cv::DMatch>> knn;
  matcher.knnMatch(query, train, knn, 2);
  for (const auto& m : knn) {
    if (m.size() == 2 && m[0].distance < ratio * m[1].distance) good.push_back(m[0]);
  }
  return good;
}

}  // namespace bodyslam::slam
