bodyslam_add_test(posenet SOURCES torchscript_export_test.cc pose_inference_test.cc pose_passes_test.cc
  DEPS bodyslam::posenet TORCH)
