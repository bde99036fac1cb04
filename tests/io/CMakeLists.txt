bodyslam_add_test(io
  SOURCES trajectory_test.cc trajectory_reference_test.cc image_io_test.cc sequence_test.cc video_test.cc ply_test.cc
  DEPS bodyslam::io)
