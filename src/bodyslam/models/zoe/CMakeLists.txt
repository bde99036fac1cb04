bodyslam_add_library(zoe
  SOURCES zoe_config.cc backbone.cc heads.cc zoe_model.cc
  DEPS bodyslam::core bodyslam::checkpoint nlohmann_json::nlohmann_json
  TORCH)
