# eval: trajectory metrics (evo's definitions), depth metrics (monodepth2's compute_errors),
# hypothesis tests (Boost.Math distributions), JSON results and the self-contained HTML report
# with SVG plots. No torch.
bodyslam_add_library(eval
  SOURCES error_stats.cc trajectory_metrics.cc depth_metrics.cc statistics.cc svg_plot.cc
          results_json.cc report.cc
  DEPS bodyslam::core bodyslam::geometry bodyslam::io Eigen3::Eigen ${OpenCV_LIBS}
       nlohmann_json::nlohmann_json Boost::boost)
