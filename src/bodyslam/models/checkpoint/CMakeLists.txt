bodyslam_add_library(checkpoint
  SOURCES state_dict_reader.cc
  DEPS bodyslam::core
  TORCH)
