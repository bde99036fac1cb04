#include "bodyslam/models/posenet/pose_passes.h"

#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>

#include "bodyslam/core/error.h"

namespace bodyslam::models {

void TurnCrop(const uint8_t* crop_rgb, int crop, const CropIntrinsics& camera,
              const Eigen::Matrix3d& turned_from_cam, uint8_t* out) {
  Eigen::Matrix3d K;
  K << camera.fx, 0, camera.cx, 0, camera.fy, camera.cy, 0, 0, 1;
  const Eigen::Matrix3d source_from_turned_pixel = K * turned_from_cam.transpose() * K.inverse();
  cv::Mat homography;
  cv::eigen2cv(source_from_turned_pixel, homography);
  const cv::Mat source(crop, crop, CV_8UC3, const_cast<uint8_t*>(crop_rgb));
  cv::Mat turned(crop, crop, CV_8UC3, out);
  cv::warpPerspective(source, turned, homography, turned.size(),
                      cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, cv::BORDER_REPLICATE);
}

std::vector<geometry::Pose3> EstimateInPasses(const CropPoseFn& network, const uint8_t* prev,
                                              const uint8_t* cur, int count, int crop,
                                              const CropIntrinsics& camera, int passes) {
  if (passes < 1) throw Error(Str("EstimateInPasses: passes is ", passes, ", at least 1"));
  std::vector<geometry::Pose3> prev_from_cur = network(prev, cur, count);
  const size_t bytes = static_cast<size_t>(crop) * crop * 3;
  std::vector<uint8_t> turned(passes > 1 ? bytes * count : 0);
  for (int pass = 1; pass < passes; ++pass) {
    for (int i = 0; i < count; ++i)
      TurnCrop(cur + i * bytes, crop, camera, prev_from_cur[i].linear(), turned.data() + i * bytes);
    const std::vector<geometry::Pose3> prev_from_turned = network(prev, turned.data(), count);
    for (int i = 0; i < count; ++i)
      prev_from_cur[i] = geometry::Orthonormalize(
          geometry::MakePose(prev_from_turned[i].linear() * prev_from_cur[i].linear(),
                             prev_from_turned[i].translation()));
  }
  return prev_from_cur;
}

}  // namespace bodyslam::models
