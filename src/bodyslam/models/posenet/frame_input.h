// The pose network's input: the exact preprocessing training and inference share.
#pragma once

#include <cstdint>

#include <opencv2/core.hpp>

namespace bodyslam::models {

struct PoseInputSpec {
  int crop = 128;          // side of the square centre crop
  int resize_shorter = 0;  // resize the shorter side to this first (0 = none)
};

// Size of a width x height frame after the optional shorter-side resize.
cv::Size ResizedFrameSize(int width, int height, int resize_shorter);

// BGR frame -> optional shorter-side resize (INTER_AREA) -> centre crop -> RGB, written to `out`
// (crop * crop * 3 bytes, row-major HWC). Returns false (writing nothing) when the frame is
// smaller than the crop.
bool CropFrameRgb(const cv::Mat& bgr, const PoseInputSpec& spec, uint8_t* out);

}  // namespace bodyslam::models
