# bench: `bodyslam bench`, the side-by-side benchmark harness (issues #7, #9), in three libraries
# so that only the translation units that include torch compile with the torch precompiled header:
#   bench_core   torch-free base: options, statistics, child processes and peak RSS, the
#                helpers every stage shares (RunPeer, Speedup, PeakFraction, LoadAverage)
#   bench_torch  the network stages (peak, train, pose in stage_networks.cc; depth) and the
#                FLOP counter: torch translation units
#   bench        the harness (RunBench, report, summary) and the torch-free stages (tsdf, slam,
#                ddp), on top of both
bodyslam_add_library(bench_core
  SOURCES stats.cc process.cc bench_options.cc stage_helpers.cc
  DEPS bodyslam::sim bodyslam::core nlohmann_json::nlohmann_json)
bodyslam_add_library(bench_torch
  SOURCES flops.cc stage_networks.cc stage_depth.cc
  DEPS bodyslam::bench_core bodyslam::training bodyslam::zoe bodyslam::posenet bodyslam::cyclevo
       bodyslam::io bodyslam::core ${OpenCV_LIBS}
  TORCH)
bodyslam_add_library(bench
  SOURCES bench.cc stage_tsdf.cc stage_slam.cc stage_ddp.cc
  DEPS bodyslam::bench_torch bodyslam::bench_core bodyslam::training bodyslam::slam
       bodyslam::slam_map bodyslam::sim bodyslam::io bodyslam::core nlohmann_json::nlohmann_json
       ${OpenCV_LIBS})
