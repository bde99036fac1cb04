// Image files: 8-bit colour images and 16-bit depth PNGs (metres = value * depth_unit_m, 0 =
// invalid).
#pragma once

#include <filesystem>
#include <opencv2/core.hpp>
#include <string>

namespace bodyslam::io {

// Reads any OpenCV-readable image as CV_8UC3 in OpenCV's BGR order (grey images are expanded,
// alpha is dropped, 16-bit colour is scaled to 8 bits). Throws bodyslam::Error naming the file when
// it is missing, empty, truncated or not an image. `display_name` (e.g. `rgb/000009.png`) replaces
// the path in messages when given.
cv::Mat ReadColorImage(const std::filesystem::path& path, const std::string& display_name = "");

// Encodes by the path's extension (cv::imencode) and writes atomically. Error naming the path.
void WriteImage(const std::filesystem::path& path, const cv::Mat& image);

// Reads a single-channel 16-bit PNG into CV_32FC1 metres (value * depth_unit_m; 0 stays 0 =
// invalid). Error naming the file when missing/corrupt or not single-channel 16-bit.
cv::Mat ReadDepthPng(const std::filesystem::path& path, double depth_unit_m,
                     const std::string& display_name = "");

// Writes CV_32FC1 (or CV_64FC1) metres as a 16-bit PNG of round(depth / depth_unit_m). Non-finite
// or <= 0 values become 0 (invalid); values over 65535 units become 0 with one warning per call.
// Atomic.
void WriteDepthPng(const std::filesystem::path& path, const cv::Mat& depth_m, double depth_unit_m);

}  // namespace bodyslam::io
