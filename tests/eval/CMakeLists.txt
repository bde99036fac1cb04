bodyslam_add_test(eval
  SOURCES conformance_test.cc
  DEPS bodyslam::eval)
