bodyslam_add_test(bench
  SOURCES stats_test.cc flops_test.cc harness_test.cc ddp_test.cc
  DEPS bodyslam::bench
  TORCH)
# The ddp stage launches the built `bodyslam` (launch, train --distributed).
add_dependencies(test_bench bodyslam)
