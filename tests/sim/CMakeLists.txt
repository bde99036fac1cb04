bodyslam_add_test(sim
  SOURCES tube_test.cc synth_test.cc path_test.cc
  DEPS bodyslam::sim bodyslam::io)
