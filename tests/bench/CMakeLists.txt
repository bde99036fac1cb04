bodyslam_add_test(bench
  SOURCES stats_test.cc flops_test.cc harness_test.cc
  DEPS bodyslam::bench
  TORCH)
