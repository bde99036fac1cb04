// TSDF fusion (Curless & Levoy 1996) into a sparse voxel-block volume, and its surface as a
// marching-cubes mesh or a point cloud.
//
// Geometry. Voxel (i, j, k) has its centre at (i, j, k) * voxel_size in the world frame. Voxels
// are grouped in cubic blocks of block_size^3; only blocks within the truncation band of observed
// surface points exist, found through a hash of block coordinates (BlockHash). Each voxel holds
// a truncated signed distance tsdf in [-1, 1] (units of the truncation distance; > 0 in front of
// the surface, towards the camera), a weight (0 = never observed) and, optionally, a colour.
//
// Signed distance: projective, measured ALONG THE PIXEL'S RAY, sdf = (d - z) * |(x/z, y/z, 1)|
// for a voxel at camera coordinates (x, y, z) and the z-depth d of the pixel it projects to
// (nearest pixel). Ray distance rather than z-difference because it is the metric distance along
// the line of sight, so the truncation band has the same width in metres across the whole image
// (with fx = 180 at 320x256 the z-difference would shrink it by up to 1.4x in the corners) and
// views of one voxel from different angles average comparable numbers; the zero crossing, and so
// the mesh, is the same either way. It is also what Open3D's ScalableTSDFVolume does, which keeps
// the two comparable. A voxel is updated when sdf >= -truncation (free space in front is
// updated with tsdf = 1, which carves spurious surfaces); voxels further behind stay untouched.
//
// Update (Curless & Levoy's running weighted average): tsdf <- (tsdf w + tsdf_obs w_obs) /
// (w + w_obs), the same for colour, w <- min(w + w_obs, max_weight), with w_obs = the call's
// weight times the pixel's incidence weight (TsdfOptions::incidence_weighting).
//
// Re-integration after pose-graph updates: Deintegrate() subtracts a frame exactly as it was
// added (same depth, colour, intrinsics, pose and weight: the update with weight -w_obs), so a
// frame whose pose changed is moved with Reintegrate(old pose, new pose). The caller (the SLAM
// loop) keeps the depth/colour of the frames it integrated (e.g. keyframes) and the pose each was
// integrated with. Exact up to float rounding while no voxel's weight has been capped by
// max_weight (0 = no cap, the default, for that reason). Voxels whose weight returns to 0 are
// reset, and blocks left with no observed voxel are freed, so Deintegrate(Integrate(x)) restores
// the previous volume, block count included. When x is not the last frame, the result equals
// fusing the other frames alone except where a later frame also updated voxels of blocks that
// only x had allocated: those keep that frame's own observations (as they would in any sparse
// volume fused in a different order; almost all are free-space values of 1).
//
// Camera model: pinhole (fx, fy, cx, cy); Intrinsics::distortion is ignored, so pass undistorted
// frames. Pixel centres at integer coordinates; each voxel reads its nearest pixel.
//
// Threads: Integrate/Deintegrate (pixel stripes for the band, then blocks for the update) and
// ExtractMesh (blocks) run on cv::parallel_for_ (OpenCV's thread pool: cv::setNumThreads).
// Results do not depend on the thread count. A TsdfVolume is not safe for concurrent calls.
//
// Cost: `bodyslam bench tsdf` measures it side by side with Open3D's ScalableTSDFVolume
// (figures in docs/performance.md).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <opencv2/core.hpp>
#include <vector>

#include "bodyslam/core/options.h"
#include "bodyslam/geometry/pose.h"
#include "bodyslam/io/ply.h"
#include "bodyslam/io/sequence.h"

namespace bodyslam::slam {

// The `map.*` config keys (`map.voxel_size` is a contract key: scripts rely on it). Lengths in
// metres.
struct TsdfOptions {
  double voxel_size = 0.001;
  double truncation = 0;
  double min_depth = 0.005;
  double max_depth = 0.3;
  int block_size = 8;
  bool integrate_color = true;
  bool incidence_weighting = true;
  double max_weight = 0;

  static constexpr double kDefaultTruncationVoxels = 4.0;
  double ResolvedTruncation() const {
    return truncation > 0 ? truncation : kDefaultTruncationVoxels * voxel_size;
  }

  void Visit(bodyslam::OptionVisitor& v);
  void Check() const;
};

// What one Integrate/Deintegrate call did.
struct IntegrateStats {
  int64_t valid_pixels = 0;      // depth pixels inside [min_depth, max_depth]
  int64_t blocks_allocated = 0;  // new blocks
  int64_t blocks_updated = 0;    // blocks in the band of this frame (visited by the update)
  int64_t blocks_freed = 0;      // blocks removed (Deintegrate)
  int64_t voxels_visited = 0;    // blocks_updated * block_size^3
  int64_t voxels_updated = 0;    // voxels whose value changed
};

class TsdfVolume {
 public:
  // Throws ConfigError when options.Check() fails.
  explicit TsdfVolume(const TsdfOptions& options = {});
  ~TsdfVolume();
  TsdfVolume(TsdfVolume&&) noexcept;
  TsdfVolume& operator=(TsdfVolume&&) noexcept;

  // Fuses one frame. depth_m: CV_32FC1 z-depth in metres (0/NaN = invalid) of K's size; bgr:
  // CV_8UC3 of the same size, or empty (no colour). world_from_cam: the camera's pose. weight > 0.
  // Throws Error on a type/size mismatch.
  IntegrateStats Integrate(const cv::Mat& depth_m, const cv::Mat& bgr, const io::Intrinsics& K,
                           const geometry::Pose3& world_from_cam, float weight = 1.0f);
  // Removes a frame added by Integrate with the same arguments (see the file comment).
  IntegrateStats Deintegrate(const cv::Mat& depth_m, const cv::Mat& bgr, const io::Intrinsics& K,
                             const geometry::Pose3& world_from_cam, float weight = 1.0f);
  // Deintegrate at old_world_from_cam, then Integrate at new_world_from_cam.
  void Reintegrate(const cv::Mat& depth_m, const cv::Mat& bgr, const io::Intrinsics& K,
                   const geometry::Pose3& old_world_from_cam,
                   const geometry::Pose3& new_world_from_cam, float weight = 1.0f);

  // Fuses a signed distance function (metres, > 0 outside/in front) given at points, for voxels
  // whose centres lie in `box`, with the same truncation rules as Integrate and colour `rgb`
  // (0..255). For analytic test scenes and synthetic maps.
  void IntegrateSdf(const std::function<double(const Eigen::Vector3d&)>& sdf,
                    const Eigen::AlignedBox3d& box, float weight = 1.0f,
                    const Eigen::Vector3f& rgb = Eigen::Vector3f(128, 128, 128));

  // Marching-cubes mesh of the zero level set over cells whose eight voxels are all observed:
  // vertices welded per voxel edge (one vertex per crossing edge, shared by every triangle
  // using it: the mesh is seamless across blocks and closed where the surface is), triangles
  // counter-clockwise seen from free space, vertex colours (RGB) interpolated along the edge
  // when colour is fused, unit normals from the TSDF's central-difference gradient, pointing
  // towards free space (the camera). Unreferenced vertices are dropped. Memory beyond the
  // returned mesh: 288 bytes per 8^3 block with a crossing edge (3 bits per voxel), 4 bytes per
  // active cell while the triangles are written, one bit per crossing edge.
  io::Mesh ExtractMesh() const;
  // The same surface points (every crossing edge) with normals and colours, no triangles.
  io::Mesh ExtractPointCloud() const;

  // Calls fn(voxel index, tsdf, weight, colour BGR 0..255) for every observed voxel (weight != 0).
  void ForEachVoxel(const std::function<void(const Eigen::Vector3i&, float, float,
                                             const Eigen::Vector3f&)>& fn) const;
  // The voxel nearest to a world point; false when it is not observed.
  bool Query(const Eigen::Vector3d& point, float* tsdf, float* weight) const;

  void Clear();
  size_t num_blocks() const;
  // Voxel storage plus the hash table.
  size_t memory_bytes() const;
  const TsdfOptions& options() const;
  double truncation() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace bodyslam::slam
