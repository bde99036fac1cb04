# cyclevo: the CycleVO networks (encoder, pose tail, conditioning, decoder, generator, PatchGAN)
# and losses in LibTorch. options.h is torch-free (config, CLI and docs include it).
bodyslam_add_library(cyclevo
  SOURCES options.cc networks.cc losses.cc
  DEPS bodyslam::core bodyslam::geometry_torch TORCH)
