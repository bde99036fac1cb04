# slam/filter: the scale UKF that fuses CycleVO's unscaled translation with the metric translation
# of the classical estimator (docs/architecture.md "The scale filter"). No torch.
bodyslam_add_library(slam_filter
  SOURCES options.cc adaptive_noise.cc ukf.cc propagator.cc updater.cc scale_filter.cc rotation_fusion.cc
  DEPS bodyslam::core bodyslam::geometry Eigen3::Eigen)
