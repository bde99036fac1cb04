# slam/odometry: the scale source of the SLAM loop on the pseudo-RGB-D pair: ORB/SIFT features +
# PnP RANSAC on the previous frame's back-projected depth, or OpenCV's dense RGB-D odometry. No torch.
bodyslam_add_library(slam_odometry
  SOURCES dense_alignment.cc features.cc pnp.cc scale_estimator.cc
  DEPS bodyslam::core bodyslam::geometry bodyslam::io Eigen3::Eigen ${OpenCV_LIBS})
