# sim: the synthetic colonoscopy renderer of `bodyslam synth` (no torch).
bodyslam_add_library(sim
  SOURCES noise.cc tube.cc synth.cc
  DEPS bodyslam::core bodyslam::geometry bodyslam::io Eigen3::Eigen ${OpenCV_LIBS})
