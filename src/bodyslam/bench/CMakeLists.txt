# bench: `bodyslam bench`, the side-by-side benchmark harness (issue #9). The network stages
# (stage_networks.cc, stage_depth.cc) and the FLOP counter are torch translation units; the
# TSDF and SLAM stages, the statistics and the process helpers are not.
bodyslam_add_library(bench
  SOURCES stats.cc process.cc bench_options.cc bench.cc flops.cc stage_networks.cc
          stage_depth.cc stage_tsdf.cc stage_slam.cc
  DEPS bodyslam::training bodyslam::slam bodyslam::slam_map bodyslam::sim bodyslam::zoe bodyslam::posenet
       bodyslam::cyclevo bodyslam::io bodyslam::core nlohmann_json::nlohmann_json ${OpenCV_LIBS}
  TORCH)
