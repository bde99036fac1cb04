#include "bodyslam/training/image_pool.h"

#include <random>

#include "bodyslam/core/error.h"
#include "bodyslam/models/posenet/module_state.h"

namespace bodyslam::training {

torch::Tensor ImagePool::Query(const torch::Tensor& images, uint64_t seed) {
  if (capacity_ == 0) return images;
  std::mt19937_64 rng(seed);
  std::vector<torch::Tensor> out;
  for (int64_t i = 0; i < images.size(0); ++i) {
    torch::Tensor image = images[i].detach().clone();
    if (static_cast<int>(stored_.size()) < capacity_) {
      stored_.push_back(image);
      out.push_back(image);
    } else if (rng() % 2 == 0) {
      const size_t k = rng() % stored_.size();
      out.push_back(stored_[k]);
      stored_[k] = image;
    } else {
      out.push_back(image);
    }
  }
  return torch::stack(out);
}

void ImagePool::Save(torch::serialize::OutputArchive& archive, const std::string& key) const {
  archive.write(key + ".count", c10::IValue(static_cast<int64_t>(stored_.size())));
  if (!stored_.empty()) archive.write(key + ".images", torch::stack(stored_).cpu());
}

void ImagePool::Load(torch::serialize::InputArchive& archive, const std::string& key,
                     const std::filesystem::path& file, const torch::Device& device) {
  stored_.clear();
  const int64_t count = models::ReadInt(archive, key + ".count", file);
  if (count == 0) return;
  torch::Tensor images;
  if (!archive.try_read(key + ".images", images) || images.size(0) != count)
    throw Error(Str("'", file.string(), "': image pool '", key, "' is damaged"));
  for (int64_t i = 0; i < count; ++i) stored_.push_back(images[i].to(device));
}

}  // namespace bodyslam::training
