# Torch-free data pipeline (pairs, loader) and the torch trainer on top of it.
bodyslam_add_library(training_data
  SOURCES pair_dataset.cc
  DEPS bodyslam::io bodyslam::posenet_input bodyslam::core ${OpenCV_LIBS} Threads::Threads)
bodyslam_add_library(training
  SOURCES train_options.cc trainer.cc train_step.cc image_pool.cc validation.cc ablation.cc distributed.cc
  DEPS bodyslam::training_data bodyslam::posenet bodyslam::cyclevo bodyslam::eval
       bodyslam::source_commit yaml-cpp TORCH)
# Distributed training uses LibTorch's c10d (ProcessGroupGloo, TCPStore); its Gloo headers come
# from Debian's libgloo-dev, the library libtorch_cpu itself links (libgloo.so.0).
find_path(BODYSLAM_GLOO_INCLUDE gloo/algorithm.h)
find_library(BODYSLAM_GLOO_LIBRARY gloo)
if(NOT BODYSLAM_GLOO_INCLUDE OR NOT BODYSLAM_GLOO_LIBRARY)
  message(FATAL_ERROR "training: Gloo headers/library not found (install Debian's libgloo-dev)")
endif()
target_include_directories(bodyslam_training PRIVATE "${BODYSLAM_GLOO_INCLUDE}")
target_link_libraries(bodyslam_training PUBLIC "${BODYSLAM_GLOO_LIBRARY}")
# train_step.cc runs at::parallel_for (OpenMP in LibTorch's headers) and `omp simd` loops.
set_source_files_properties(train_step.cc PROPERTIES COMPILE_OPTIONS "-fopenmp"
                            SKIP_PRECOMPILE_HEADERS ON)
