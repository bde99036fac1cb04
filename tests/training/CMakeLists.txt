bodyslam_add_test(training PART data SOURCES pair_dataset_test.cc
  DEPS bodyslam::training_data bodyslam::io)
bodyslam_add_test(training PART trainer SOURCES trainer_test.cc
  DEPS bodyslam::training bodyslam::sim bodyslam::io TORCH)
