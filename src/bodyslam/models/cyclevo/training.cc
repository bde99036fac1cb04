#include "bodyslam/models/cyclevo/training.h"

#include <ATen/CPUGeneratorImpl.h>

#include <mutex>

#include "bodyslam/core/config.h"
#include "bodyslam/core/error.h"
#include "bodyslam/core/file_util.h"

namespace bodyslam::cyclevo {

namespace {

constexpr const char* kFormat = "bodyslam.cyclevo.train.v1";

torch::optim::AdamOptions Adam(const OptimizerOptions& o) {
  o.Check();
  return torch::optim::AdamOptions(o.lr).betas({o.beta1, o.beta2});
}

std::string NetworkYaml(const NetworkOptions& options) { return ToYaml(options, false); }

// The first line of a c10::Error (the rest is a C++ stack trace).
std::string FirstLine(const std::string& message) { return message.substr(0, message.find('\n')); }

torch::serialize::InputArchive OpenArchive(const std::filesystem::path& path,
                                           const torch::Device& device) {
  if (!std::filesystem::exists(path)) throw Error(Str(path.string(), ": no such checkpoint"));
  torch::serialize::InputArchive archive;
  try {
    archive.load_from(path.string(), device);
  } catch (const c10::Error& e) {
    throw Error(Str(path.string(), ": not a readable checkpoint (", FirstLine(e.what()), ")"));
  }
  c10::IValue format;
  if (!archive.try_read("format", format) || !format.isString() ||
      format.toStringRef() != kFormat) {
    throw Error(
        Str(path.string(), ": not a CycleVO training checkpoint (expected format ", kFormat, ")"));
  }
  return archive;
}

}  // namespace

ImagePool::ImagePool(int capacity) : capacity_(capacity) {
  TORCH_CHECK(capacity >= 0, "cyclevo: ImagePool capacity must be >= 0, got ", capacity);
}

torch::Tensor ImagePool::Query(const torch::Tensor& images) {
  const torch::Tensor input = images.detach();
  if (capacity_ == 0) return input;
  std::vector<torch::Tensor> out;
  out.reserve(input.size(0));
  for (int64_t i = 0; i < input.size(0); ++i) {
    torch::Tensor image = input[i].clone();
    if (size() < capacity_) {
      images_.push_back(image);
      out.push_back(image);
    } else if (torch::rand({1}).item<double>() > 0.5) {
      const int64_t k = torch::randint(0, capacity_, {1}).item<int64_t>();
      out.push_back(images_[k]);
      images_[k] = image;
    } else {
      out.push_back(image);
    }
  }
  return torch::stack(out);
}

void ImagePool::Save(torch::serialize::OutputArchive& archive) const {
  archive.write("count", c10::IValue(static_cast<int64_t>(images_.size())));
  if (!images_.empty()) archive.write("images", torch::stack(images_));
}

void ImagePool::Load(torch::serialize::InputArchive& archive, const torch::Device& device,
                     const std::string& what) {
  c10::IValue count;
  archive.read("count", count);
  if (count.toInt() > capacity_) {
    throw Error(Str(what, ": the image pool holds ", count.toInt(),
                    " images, more than its capacity ", capacity_));
  }
  images_.clear();
  if (count.toInt() == 0) return;
  torch::Tensor stacked;
  archive.read("images", stacked);
  stacked = stacked.to(device);
  for (int64_t i = 0; i < stacked.size(0); ++i) images_.push_back(stacked[i]);
}

CycleVONetworks::CycleVONetworks(const NetworkOptions& network_options)
    : options(network_options),
      g_ab(network_options),
      g_ba(network_options),
      d_a(network_options),
      d_b(network_options) {}

void CycleVONetworks::To(const torch::Device& device) {
  g_ab->to(device);
  g_ba->to(device);
  d_a->to(device);
  d_b->to(device);
}

void CycleVONetworks::Train(bool on) {
  g_ab->train(on);
  g_ba->train(on);
  d_a->train(on);
  d_b->train(on);
}

std::vector<torch::Tensor> CycleVONetworks::GeneratorParameters() const {
  std::vector<torch::Tensor> params = g_ab->parameters();
  for (const torch::Tensor& p : g_ba->parameters()) params.push_back(p);
  return params;
}

CycleVOOptimizers::CycleVOOptimizers(CycleVONetworks& networks, const OptimizerOptions& options)
    : generators(networks.GeneratorParameters(), Adam(options)),
      d_a(networks.d_a->parameters(), Adam(options)),
      d_b(networks.d_b->parameters(), Adam(options)) {}

void CycleVOOptimizers::SetLearningRate(double lr) {
  for (torch::optim::Adam* adam : {&generators, &d_a, &d_b}) {
    for (auto& group : adam->param_groups()) {
      static_cast<torch::optim::AdamOptions&>(group.options()).lr(lr);
    }
  }
}

std::vector<std::pair<std::string, double>> TrainStepResult::Named() const {
  return {{"loss_g", total},
          {"adv_ab", adversarial_ab},
          {"adv_ba", adversarial_ba},
          {"cyc_img", image_cycle},
          {"cyc_pose", pose_cycle},
          {"cyc_rot", pose_rotation},
          {"cyc_trans", pose_translation},
          {"identity", identity},
          {"loss_d_a", discriminator_a},
          {"loss_d_b", discriminator_b}};
}

TrainStepResult TrainStep(CycleVONetworks& networks, CycleVOOptimizers& optimizers,
                          const torch::Tensor& f1, const torch::Tensor& f2,
                          const LossOptions& options, CycleVOImagePools* pools) {
  TrainStepResult r;
  // Generators (D_A, D_B frozen inside ComputeGeneratorLosses).
  optimizers.generators.zero_grad();
  GeneratorLosses g = ComputeGeneratorLosses(networks.g_ab, networks.g_ba, networks.d_a,
                                             networks.d_b, f1, f2, options);
  g.total.backward();
  optimizers.generators.step();
  r.total = g.total.item<double>();
  r.adversarial_ab = g.adversarial_ab.item<double>();
  r.adversarial_ba = g.adversarial_ba.item<double>();
  r.image_cycle = g.image_cycle.item<double>();
  r.pose_cycle = g.pose_cycle.item<double>();
  r.pose_rotation = g.pose_rotation.item<double>();
  r.pose_translation = g.pose_translation.item<double>();
  r.identity = g.identity.item<double>();
  r.fake1 = g.fake1.detach();
  r.fake2 = g.fake2.detach();
  r.rec1 = g.rec1.detach();
  r.rec2 = g.rec2.detach();
  g = GeneratorLosses{};  // free the generator graph before the discriminator passes

  // D_A judges previous frames: real f1 against fake1 = G_BA(f2); D_B: f2 against fake2.
  const torch::Tensor fake_a = pools != nullptr ? pools->a.Query(r.fake1) : r.fake1;
  const torch::Tensor fake_b = pools != nullptr ? pools->b.Query(r.fake2) : r.fake2;
  optimizers.d_a.zero_grad();
  const torch::Tensor loss_a =
      DiscriminatorLoss(networks.d_a->forward(f1), networks.d_a->forward(fake_a));
  loss_a.backward();
  optimizers.d_a.step();
  optimizers.d_b.zero_grad();
  const torch::Tensor loss_b =
      DiscriminatorLoss(networks.d_b->forward(f2), networks.d_b->forward(fake_b));
  loss_b.backward();
  optimizers.d_b.step();
  r.discriminator_a = loss_a.item<double>();
  r.discriminator_b = loss_b.item<double>();
  return r;
}

void SaveCheckpoint(const std::filesystem::path& path, const CycleVONetworks& networks,
                    const CycleVOOptimizers& optimizers, const CheckpointState& state,
                    const CycleVOImagePools* pools) {
  torch::serialize::OutputArchive archive;
  archive.write("format", c10::IValue(std::string(kFormat)));
  archive.write("step", c10::IValue(state.step));
  archive.write("epoch", c10::IValue(state.epoch));
  archive.write("config_yaml", c10::IValue(state.config_yaml));
  archive.write("trainer_state", c10::IValue(state.trainer_state));
  archive.write("network_yaml", c10::IValue(NetworkYaml(networks.options)));
  const auto write_module = [&](const char* key, const torch::nn::Module& module) {
    torch::serialize::OutputArchive sub;
    module.save(sub);
    archive.write(key, sub);
  };
  write_module("g_ab", *networks.g_ab);
  write_module("g_ba", *networks.g_ba);
  write_module("d_a", *networks.d_a);
  write_module("d_b", *networks.d_b);
  const auto write_optimizer = [&](const char* key, const torch::optim::Optimizer& optimizer) {
    torch::serialize::OutputArchive sub;
    optimizer.save(sub);
    archive.write(key, sub);
  };
  write_optimizer("optim_g", optimizers.generators);
  write_optimizer("optim_d_a", optimizers.d_a);
  write_optimizer("optim_d_b", optimizers.d_b);
  if (pools != nullptr) {
    for (const auto& [key, pool] :
         {std::pair<const char*, const ImagePool*>{"pool_a", &pools->a}, {"pool_b", &pools->b}}) {
      torch::serialize::OutputArchive sub;
      pool->Save(sub);
      archive.write(key, sub);
    }
  }
  {
    auto generator = at::detail::getDefaultCPUGenerator();
    std::lock_guard<std::mutex> lock(generator.mutex());
    archive.write("rng_cpu", generator.get_state());
  }
  WriteFileAtomic(path, [&](std::ostream& out) {
    try {
      archive.save_to(out);
    } catch (const c10::Error& e) {
      throw Error(
          Str(path.string(), ": cannot serialise the checkpoint (", FirstLine(e.what()), ")"));
    }
  });
}

CheckpointState LoadCheckpoint(const std::filesystem::path& path, CycleVONetworks& networks,
                               CycleVOOptimizers* optimizers, const torch::Device& device,
                               bool restore_rng, CycleVOImagePools* pools) {
  torch::serialize::InputArchive archive = OpenArchive(path, device);
  CheckpointState state;
  try {
    c10::IValue value;
    archive.read("network_yaml", value);
    if (value.toStringRef() != NetworkYaml(networks.options)) {
      throw Error(Str(path.string(), ": the checkpoint's networks differ from the configured ",
                      "ones (build them from ReadCheckpointNetworkOptions); checkpoint:\n",
                      value.toStringRef()));
    }
    archive.read("step", value);
    state.step = value.toInt();
    archive.read("epoch", value);
    state.epoch = value.toInt();
    archive.read("config_yaml", value);
    state.config_yaml = value.toStringRef();
    archive.read("trainer_state", value);
    state.trainer_state = value.toStringRef();

    networks.To(device);
    const auto read_module = [&](const char* key, torch::nn::Module& module) {
      torch::serialize::InputArchive sub;
      archive.read(key, sub);
      module.load(sub);
    };
    read_module("g_ab", *networks.g_ab);
    read_module("g_ba", *networks.g_ba);
    read_module("d_a", *networks.d_a);
    read_module("d_b", *networks.d_b);
    if (optimizers != nullptr) {
      const auto read_optimizer = [&](const char* key, torch::optim::Optimizer& optimizer) {
        torch::serialize::InputArchive sub;
        archive.read(key, sub);
        optimizer.load(sub);
      };
      read_optimizer("optim_g", optimizers->generators);
      read_optimizer("optim_d_a", optimizers->d_a);
      read_optimizer("optim_d_b", optimizers->d_b);
    }
    if (pools != nullptr) {
      for (const auto& [key, pool] :
           {std::pair<const char*, ImagePool*>{"pool_a", &pools->a}, {"pool_b", &pools->b}}) {
        torch::serialize::InputArchive sub;
        if (archive.try_read(key, sub)) {
          pool->Load(sub, device, Str(path.string(), ": ", key));
        } else {
          *pool = ImagePool(pool->capacity());  // saved without pools: start empty
        }
      }
    }
    if (restore_rng) {
      torch::Tensor rng;
      archive.read("rng_cpu", rng);
      auto generator = at::detail::getDefaultCPUGenerator();
      std::lock_guard<std::mutex> lock(generator.mutex());
      generator.set_state(rng.to(torch::kCPU));
    }
  } catch (const c10::Error& e) {
    throw Error(Str(path.string(), ": cannot restore the checkpoint (", FirstLine(e.what()), ")"));
  }
  return state;
}

NetworkOptions ReadCheckpointNetworkOptions(const std::filesystem::path& path) {
  torch::serialize::InputArchive archive = OpenArchive(path, torch::kCPU);
  c10::IValue value;
  try {
    archive.read("network_yaml", value);
  } catch (const c10::Error& e) {
    throw Error(Str(path.string(), ": no network options (", FirstLine(e.what()), ")"));
  }
  return LoadOptions<NetworkOptions>(
      ConfigSource::FromString(value.toStringRef(), path.string() + ":network_yaml"));
}

}  // namespace bodyslam::cyclevo
