// Builders of the datasets' own file formats for the reader tests: tar.gz / zip archives
// (libarchive), a float32 3-sample TIFF in X, Y, Z sample order as SCARED's files store it (written
// byte by byte, so the test does not rely on OpenCV's own sample order), .xlsx workbooks, and
// smooth camera motion with known poses.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <opencv2/core.hpp>
#include <string>
#include <utility>
#include <vector>

#include "bodyslam/geometry/pose.h"

namespace bodyslam::testing {

using ArchiveEntries = std::vector<std::pair<std::string, std::string>>;  // name, bytes
// `zip` = false: a gzip-compressed tar (pax); true: a zip.
void WriteArchive(const std::filesystem::path& path, const ArchiveEntries& entries, bool zip);

// Uncompressed little-endian TIFF, 3 float32 samples per pixel (contiguous, in the Mat's channel
// order: channel 0 is the file's first sample), photometric RGB, as tifffile writes an (H, W, 3)
// float32 array.
std::string Float3Tiff(const cv::Mat& xyz);

// cv::imencode to bytes by extension (".png", ".tiff").
std::string Encode(const std::string& ext, const cv::Mat& image);

void WriteText(const std::filesystem::path& path, const std::string& text);

// An .xlsx workbook with one sheet whose worksheet XML body (the <row> elements) and shared
// strings are given verbatim, packed with the parts Excel writes.
void WriteXlsx(const std::filesystem::path& path, const std::string& sheet_rows_xml,
               const std::vector<std::string>& shared_strings);

// A smooth trajectory of n camera poses (world_from_cam), a few mm and degrees apart.
std::vector<geometry::Pose3> Motion(int n);

// A test image: a gradient plus a frame-dependent offset (smooth, so lossy codecs stay close).
cv::Mat Pattern(int width, int height, int frame);

}  // namespace bodyslam::testing
