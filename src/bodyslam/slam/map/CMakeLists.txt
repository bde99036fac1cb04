# slam_map: TSDF fusion into a sparse voxel-block volume, marching cubes, point-to-mesh distances
# and the preview renderer. No torch.
bodyslam_add_library(slam_map
  SOURCES tsdf_volume.cc marching_cubes.cc mesh_distance.cc preview.cc
  DEPS bodyslam::core bodyslam::geometry bodyslam::io Eigen3::Eigen ${OpenCV_LIBS})
