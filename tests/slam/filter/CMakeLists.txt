bodyslam_add_test(slam PART filter
  SOURCES ukf_test.cc scale_filter_test.cc rotation_fusion_test.cc adaptive_noise_test.cc
  DEPS bodyslam::slam_filter)
