set(_odometry_test_sources dense_alignment_test.cc features_test.cc scale_estimator_test.cc
                            test_scene.cc)
set(_odometry_test_deps bodyslam::slam_odometry)
# Frames of `bodyslam synth` when the renderer (module sim) is built.
if(TARGET bodyslam::sim)
  list(APPEND _odometry_test_sources synth_odometry_test.cc)
  list(APPEND _odometry_test_deps bodyslam::sim)
endif()
bodyslam_add_test(slam PART odometry SOURCES ${_odometry_test_sources} DEPS ${_odometry_test_deps})
