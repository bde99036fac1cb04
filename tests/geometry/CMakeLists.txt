bodyslam_add_test(geometry
  SOURCES rotation_test.cc pose_test.cc umeyama_test.cc torch_quaternion_test.cc
  DEPS bodyslam::geometry bodyslam::geometry_torch
  TORCH)
