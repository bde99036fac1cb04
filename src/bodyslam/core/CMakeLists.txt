bodyslam_add_library(core
  SOURCES error.cc config.cc file_util.cc log.cc timer.cc runtime_options.cc
  DEPS yaml-cpp opencv_core Threads::Threads)
