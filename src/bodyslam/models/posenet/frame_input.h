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

// The same geometry for a z-depth map (CV_32FC1, metres, 0 = no depth): area resize of the depth
// and of its validity, a pixel keeps a depth only where every source pixel under it had one;
// then the centre crop, written to `out` (crop * crop floats). False when smaller than the crop.
bool CropDepth(const cv::Mat& depth, const PoseInputSpec& spec, float* out);

// Pinhole intrinsics of the crop, in its pixels (pixel centres at integers).
struct CropIntrinsics {
  double fx = 0, fy = 0, cx = 0, cy = 0;
};
// The intrinsics of a width x height frame (fx, fy, cx, cy) after CropFrameRgb's resize and crop:
// the focal lengths scale with the resize, the principal point as the pixel grid does
// ((c + 0.5) * scale - 0.5), then shifts by the crop's offset.
CropIntrinsics CropFrameIntrinsics(int width, int height, double fx, double fy, double cx,
                                   double cy, const PoseInputSpec& spec);

}  // namespace bodyslam::models
