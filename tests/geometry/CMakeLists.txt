bodyslam_add_test(geometry
  SOURCES rotation_test.cc pose_test.cc umeyama_test.cc torch_quaternion_test.cc
  DEPS bodyslam::geometry bodyslam::geometry_torch
  TORCH)
# Only torch_quaternion_test.cc needs torch: keep the torch precompiled header (a forced include
# of <torch/torch.h>) away from the Eigen-only tests.
set_source_files_properties(rotation_test.cc pose_test.cc umeyama_test.cc
  PROPERTIES SKIP_PRECOMPILE_HEADERS ON)
