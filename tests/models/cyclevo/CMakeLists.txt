bodyslam_add_test(cyclevo
  SOURCES networks_test.cc dense_flow_test.cc losses_test.cc view_synthesis_test.cc roll_learning_test.cc fast_layers_test.cc
          winograd_conv_test.cc
  DEPS bodyslam::cyclevo TORCH)
