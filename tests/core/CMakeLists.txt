bodyslam_add_test(core SOURCES config_test.cc file_util_test.cc timer_test.cc DEPS bodyslam::core)
