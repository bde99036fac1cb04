#include "bodyslam/models/posenet/frame_input.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

namespace bodyslam::models {

cv::Size ResizedFrameSize(int width, int height, int resize_shorter) {
  if (resize_shorter <= 0) return {width, height};
  const double scale = static_cast<double>(resize_shorter) / std::min(width, height);
  return {std::max(1, static_cast<int>(std::lround(width * scale))),
          std::max(1, static_cast<int>(std::lround(height * scale)))};
}

bool CropFrameRgb(const cv::Mat& bgr, const PoseInputSpec& spec, uint8_t* out) {
  cv::Mat frame = bgr;
  const cv::Size size = ResizedFrameSize(bgr.cols, bgr.rows, spec.resize_shorter);
  if (size != bgr.size()) cv::resize(bgr, frame, size, 0, 0, cv::INTER_AREA);
  if (frame.cols < spec.crop || frame.rows < spec.crop) return false;
  const cv::Rect roi((frame.cols - spec.crop) / 2, (frame.rows - spec.crop) / 2, spec.crop,
                     spec.crop);
  cv::Mat rgb(spec.crop, spec.crop, CV_8UC3, out);
  cv::cvtColor(frame(roi), rgb, cv::COLOR_BGR2RGB);
  return true;
}

bool CropDepth(const cv::Mat& depth, const PoseInputSpec& spec, float* out) {
  CV_Assert(depth.type() == CV_32FC1);
  const cv::Size size = ResizedFrameSize(depth.cols, depth.rows, spec.resize_shorter);
  if (size.width < spec.crop || size.height < spec.crop) return false;
  const cv::Rect roi((size.width - spec.crop) / 2, (size.height - spec.crop) / 2, spec.crop,
                     spec.crop);
  cv::Mat out_map(spec.crop, spec.crop, CV_32FC1, out);
  if (size == depth.size()) {
    depth(roi).copyTo(out_map);
    return true;
  }
  cv::Mat valid, resized, resized_valid;
  cv::Mat(depth > 0).convertTo(valid, CV_32F, 1.0 / 255.0);
  cv::resize(depth, resized, size, 0, 0, cv::INTER_AREA);
  cv::resize(valid, resized_valid, size, 0, 0, cv::INTER_AREA);
  for (int y = 0; y < spec.crop; ++y) {
    const float* d = resized.ptr<float>(roi.y + y) + roi.x;
    const float* v = resized_valid.ptr<float>(roi.y + y) + roi.x;
    float* o = out_map.ptr<float>(y);
    // An area average over pixels that all have a depth (up to float rounding of the weights).
    for (int x = 0; x < spec.crop; ++x) o[x] = v[x] > 0.999f ? d[x] / v[x] : 0.0f;
  }
  return true;
}

CropIntrinsics CropFrameIntrinsics(int width, int height, double fx, double fy, double cx,
                                   double cy, const PoseInputSpec& spec) {
  const cv::Size size = ResizedFrameSize(width, height, spec.resize_shorter);
  const double sx = static_cast<double>(size.width) / width;
  const double sy = static_cast<double>(size.height) / height;
  const double x0 = (size.width - spec.crop) / 2, y0 = (size.height - spec.crop) / 2;
  return {fx * sx, fy * sy, (cx + 0.5) * sx - 0.5 - x0, (cy + 0.5) * sy - 0.5 - y0};
}

}  // namespace bodyslam::models
