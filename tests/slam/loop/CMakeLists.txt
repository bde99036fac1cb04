# The frame loop of `bodyslam infer` on small synthetic sequences (module sim renders them).
bodyslam_add_test(slam PART loop
  SOURCES frame_loop_test.cc loop_closure_test.cc real_frames_test.cc feature_mode_test.cc
          memory_bound_test.cc depth_writer_test.cc default_pipeline_test.cc
  DEPS bodyslam::slam bodyslam::sim bodyslam::eval TORCH)
