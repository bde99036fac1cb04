# Torch-free data pipeline (pairs, loader) and the torch trainer on top of it.
bodyslam_add_library(training_data
  SOURCES pair_dataset.cc
  DEPS bodyslam::io bodyslam::core ${OpenCV_LIBS} Threads::Threads)
