# io: trajectories (TUM/KITTI), images and 16-bit depth PNGs, video, sequences, PLY. No torch.
bodyslam_add_library(io
  SOURCES trajectory.cc image_io.cc video.cc sequence.cc ply.cc
  DEPS bodyslam::core bodyslam::geometry Eigen3::Eigen ${OpenCV_LIBS} yaml-cpp)
