# slam/graph: keyframe selection, loop detection (feature-verified revisits) and the Ceres pose
# graph over keyframes. No torch; Ceres (and its glog) stay inside the .cc files.
bodyslam_add_library(slam_graph
  SOURCES keyframes.cc edge_covariance.cc pose_graph.cc loop_detector.cc
  DEPS bodyslam::core bodyslam::geometry bodyslam::slam_odometry Eigen3::Eigen ${OpenCV_LIBS})
target_link_libraries(bodyslam_slam_graph PRIVATE Ceres::ceres)
