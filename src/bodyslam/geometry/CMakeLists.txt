# geometry: SO(3)/SE(3)/Sim(3) on Eigen and Umeyama alignment (no torch), plus geometry_torch,
# the batched differentiable quaternion conversions on torch tensors.
bodyslam_add_library(geometry
  SOURCES rotation.cc pose.cc sim3.cc umeyama.cc
  DEPS bodyslam::core Eigen3::Eigen)

bodyslam_add_library(geometry_torch
  SOURCES torch_quaternion.cc
  DEPS bodyslam::geometry TORCH)
