bodyslam_add_test(slam PART graph
  SOURCES pose_graph_test.cc keyframes_test.cc loop_detector_test.cc ukf_information_test.cc
          ../odometry/test_scene.cc
  DEPS bodyslam::slam_graph bodyslam::slam_filter)
target_include_directories(test_slam_graph PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/../odometry")
