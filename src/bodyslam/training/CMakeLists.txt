# Torch-free data pipeline (pairs, loader) and the torch trainer on top of it.
bodyslam_add_library(training_data
  SOURCES pair_dataset.cc
  DEPS bodyslam::io bodyslam::posenet_input bodyslam::core ${OpenCV_LIBS} Threads::Threads)
bodyslam_add_library(training
  SOURCES train_options.cc trainer.cc validation.cc ablation.cc
  DEPS bodyslam::training_data bodyslam::posenet bodyslam::cyclevo bodyslam::eval TORCH)
