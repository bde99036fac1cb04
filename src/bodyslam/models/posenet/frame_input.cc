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

}  // namespace bodyslam::models
