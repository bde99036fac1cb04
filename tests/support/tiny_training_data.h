// Tiny CycleVO training data and config for the training tests (tests/training): a small rendered
// sequence and a network small enough that a step takes milliseconds. Header-only; the test
// executable links bodyslam::sim and bodyslam::training.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <map>
#include <mutex>
#include <string>
#include <utility>

#include "bodyslam/sim/synth.h"
#include "bodyslam/training/train_options.h"

namespace bodyslam::testing {

// A 64x48 rendered sequence (fx 40) of `frames` frames and scene `seed`, rendered once per
// process into the system temporary folder and reused by every test of the executable.
inline const std::filesystem::path& TinySyntheticSequence(int frames, int64_t seed) {
  static std::mutex mutex;
  static std::map<std::pair<int, int64_t>, std::filesystem::path> rendered;
  const std::lock_guard<std::mutex> lock(mutex);
  auto it = rendered.find({frames, seed});
  if (it != rendered.end()) return it->second;
  const std::filesystem::path dir = std::filesystem::temp_directory_path() /
                                    ("bodyslam_tiny_seq_f" + std::to_string(frames) + "_s" +
                                     std::to_string(seed) + "_" + std::to_string(::getpid()));
  sim::SynthOptions o;
  o.frames = frames;
  o.width = 64;
  o.height = 48;
  o.fx = o.fy = 40;
  o.seed = seed;
  sim::RenderSynthetic(o, dir);
  return rendered.emplace(std::make_pair(frames, seed), dir).first->second;
}

// A tiny CycleVO on `train`: crop 32, encoder 4-8-16, one residual block, pose tail 16/8,
// discriminators 4 wide with 2 layers, one data worker, one thread, warnings only. The training
// schedule (batch, steps, pool, samples, checkpoints, validation) is each test's own.
inline training::CycleVoTrainConfig TinyTrainConfig(const std::filesystem::path& train) {
  training::CycleVoTrainConfig c;
  c.data.train = {train};
  c.data.crop = 32;
  c.data.workers = 1;
  c.model.encoder_widths = {4, 8, 16};
  c.model.residual_blocks = 1;
  c.model.pose_conv_width = 16;
  c.model.pose_hidden = 8;
  c.model.discriminator.base_width = 4;
  c.model.discriminator.n_layers = 2;
  c.runtime.threads = 1;
  c.runtime.log_level = log::Level::kWarning;
  return c;
}

}  // namespace bodyslam::testing
