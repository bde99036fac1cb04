// CycleGAN's ImagePool: with probability 1/2 a generated image is swapped for a stored older one
// before the discriminator sees it. Its random draws are seeded per query (the trainer passes a
// seed mixed from (train.seed, step)), so it has no RNG state to checkpoint; its contents are.
#pragma once

#include <torch/torch.h>

#include <filesystem>
#include <string>
#include <vector>

namespace bodyslam::training {

class ImagePool {
 public:
  explicit ImagePool(int capacity) : capacity_(capacity) {}
  // `images` [B, ...] -> [B, ...]; capacity 0 returns `images` unchanged.
  torch::Tensor Query(const torch::Tensor& images, uint64_t seed);
  // Under `key + ".count"` / `key + ".images"`; Load throws an Error naming `file` when damaged.
  void Save(torch::serialize::OutputArchive& archive, const std::string& key) const;
  void Load(torch::serialize::InputArchive& archive, const std::string& key,
            const std::filesystem::path& file, const torch::Device& device);

 private:
  int capacity_;
  std::vector<torch::Tensor> stored_;
};

}  // namespace bodyslam::training
