# posenet: the pose network as inference uses it (exported pose files, training checkpoints),
# strict module-state serialization, and the frame preprocessing shared with training.
bodyslam_add_library(posenet_input SOURCES frame_input.cc pose_passes.cc
  DEPS bodyslam::geometry bodyslam::core ${OpenCV_LIBS})
bodyslam_add_library(posenet
  SOURCES module_state.cc pose_inference.cc pose_network.cc torchscript_export.cc
  DEPS bodyslam::torch_runtime bodyslam::posenet_input bodyslam::cyclevo bodyslam::geometry bodyslam::core TORCH)
