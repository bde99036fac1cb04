bodyslam_add_test(training PART data SOURCES pair_dataset_test.cc
  DEPS bodyslam::training_data bodyslam::io)
bodyslam_add_test(training PART trainer SOURCES trainer_test.cc train_step_test.cc
  DEPS bodyslam::training bodyslam::sim bodyslam::io TORCH)
# Data-parallel training: spawns the built `bodyslam` (launch, train --distributed) as real ranks.
bodyslam_add_test(training PART distributed SOURCES distributed_test.cc
  DEPS bodyslam::training bodyslam::sim TORCH)
add_dependencies(test_training_distributed bodyslam)
# Does CycleVO learn pose? A tiny warp-recipe run scored against the first-step baseline (~1-3 min).
bodyslam_add_test(training PART learning SOURCES learning_test.cc
  DEPS bodyslam::training bodyslam::sim bodyslam::io TORCH)
