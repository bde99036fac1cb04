bodyslam_add_test(depth SOURCES depth_backend_test.cc DEPS bodyslam::depth bodyslam::io TORCH)
