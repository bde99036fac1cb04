#include "bodyslam/training/pair_dataset.h"

#include <algorithm>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <exception>
#include <map>
#include <mutex>
#include <numeric>
#include <opencv2/imgproc.hpp>
#include <random>
#include <thread>

#include "bodyslam/core/error.h"
#include "bodyslam/core/log.h"
#include "bodyslam/core/seed.h"
#include "bodyslam/io/sequence.h"
#include "bodyslam/models/posenet/frame_input.h"

namespace bodyslam::training {
namespace fs = std::filesystem;

// Frame readers are stateful (videos decode forward), so each thread borrows its own set.
struct PairDataset::Impl {
  using ReaderSet = std::vector<std::unique_ptr<io::Sequence>>;

  std::mutex pool_mutex;
  std::vector<std::unique_ptr<ReaderSet>> pool;

  struct CachedFrame {
    std::vector<uint8_t> rgb;
    std::vector<float> depth;  // empty unless data.depth: sequence
  };
  std::mutex cache_mutex;
  std::map<std::pair<int, int>, CachedFrame> cache;
  size_t cache_bytes = 0, cache_budget = 0;

  std::mutex skipped_mutex;
  std::vector<std::string> skipped;

  std::unique_ptr<ReaderSet> Borrow(size_t num_sources) {
    std::lock_guard<std::mutex> lock(pool_mutex);
    if (!pool.empty()) {
      auto set = std::move(pool.back());
      pool.pop_back();
      return set;
    }
    auto set = std::make_unique<ReaderSet>();
    set->resize(num_sources);
    return set;
  }
  void Return(std::unique_ptr<ReaderSet> set) {
    std::lock_guard<std::mutex> lock(pool_mutex);
    pool.push_back(std::move(set));
  }
};

PairDataset::PairDataset(const std::vector<fs::path>& sources, const DataOptions& options)
    : sources_(sources), options_(options), impl_(std::make_unique<Impl>()) {
  if (sources_.empty()) throw ConfigError("data.train", "no training sources given");
  impl_->cache_budget = static_cast<size_t>(options.cache_mb) << 20;
  auto readers = impl_->Borrow(sources_.size());
  for (size_t s = 0; s < sources_.size(); ++s) {
    auto sequence = std::make_unique<io::Sequence>(io::Sequence::Open(sources_[s]));
    const io::Intrinsics& intr = sequence->intrinsics();
    const cv::Size size = models::ResizedFrameSize(intr.width, intr.height, options.resize_shorter);
    if (size.width < options.crop || size.height < options.crop)
      throw ConfigError("data.crop",
                        Str("crop ", options.crop, " is larger than the frames of '",
                            sources_[s].string(), "' (", size.width, "x", size.height,
                            options.resize_shorter > 0 ? " after resize_shorter" : "", ")"));
    if (options.depth == DataDepth::kSequence && !sequence->has_depth())
      throw ConfigError(
          "data.depth",
          Str("'", sources_[s].string(), "' has no depth/ maps (data.depth: sequence reads them)"));
    const models::CropIntrinsics k =
        models::CropFrameIntrinsics(intr.width, intr.height, intr.fx, intr.fy, intr.cx, intr.cy,
                                    {options.crop, options.resize_shorter});
    crop_intrinsics_.push_back({static_cast<float>(k.fx), static_cast<float>(k.fy),
                                static_cast<float>(k.cx), static_cast<float>(k.cy)});
    const int n = static_cast<int>(sequence->size());
    const int step_max = std::max(options.step, options.step_max);
    for (int step = options.step; step <= step_max; ++step) {
      for (int i = 0; i + step < n; ++i) {
        pairs_.push_back({static_cast<int>(s), i, i + step});
        if (options.reverse) pairs_.push_back({static_cast<int>(s), i + step, i});
      }
    }
    (*readers)[s] = std::move(sequence);
  }
  impl_->Return(std::move(readers));
  if (pairs_.empty())
    throw ConfigError("data.train", Str("the sources hold no frame pairs at step ", options.step));
}

PairDataset::~PairDataset() = default;

std::vector<std::string> PairDataset::skipped() const {
  std::lock_guard<std::mutex> lock(impl_->skipped_mutex);
  return impl_->skipped;
}

namespace {

// Decode + the pose network's preprocessing (resize, centre crop, BGR->RGB), into `out`.
void PrepareFrame(io::Sequence& sequence, int frame, const DataOptions& o, uint8_t* out) {
  const cv::Mat bgr = sequence.Rgb(static_cast<size_t>(frame));
  if (!models::CropFrameRgb(bgr, {o.crop, o.resize_shorter}, out))
    throw Error(Str(sequence.FrameName(frame), ": frame ", bgr.cols, "x", bgr.rows,
                    " is smaller than data.crop ", o.crop));
}

void PrepareDepth(io::Sequence& sequence, int frame, const DataOptions& o, float* out) {
  if (!models::CropDepth(sequence.Depth(static_cast<size_t>(frame)), {o.crop, o.resize_shorter},
                         out))
    throw Error(
        Str(sequence.FrameName(frame), ": its depth map is smaller than data.crop ", o.crop));
}

// Random flip (frames, depth and principal point together) and a brightness/contrast jitter;
// with color_jitter > 0 also a gain per channel and a gamma for the pair and a gain per frame.
void Augment(uint64_t seed, int crop, double color_jitter, uint8_t* a, uint8_t* b,
             const PairGeometry& geometry) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> contrast(0.9f, 1.1f), brightness(-20.f, 20.f);
  const bool flip = (rng() & 1u) != 0;
  const float c = contrast(rng), d = brightness(rng);
  uint8_t lut[256];
  for (int v = 0; v < 256; ++v)
    lut[v] = cv::saturate_cast<uint8_t>(c * (static_cast<float>(v) - 128.f) + 128.f + d);
  for (uint8_t* img : {a, b}) {
    cv::Mat m(crop, crop, CV_8UC3, img);
    if (flip) cv::flip(m, m, 1);
    for (size_t k = 0; k < static_cast<size_t>(crop) * crop * 3; ++k) img[k] = lut[img[k]];
  }
  if (color_jitter > 0) {
    // Drawn after the above, so that color_jitter 0 reproduces the earlier augmentation exactly.
    std::uniform_real_distribution<double> log_factor(-color_jitter, color_jitter);
    double channel_gain[3];
    for (double& g : channel_gain) g = std::exp(log_factor(rng));
    const double gamma = std::exp(log_factor(rng));
    for (uint8_t* img : {a, b}) {
      const double frame_gain = std::exp(log_factor(rng));
      uint8_t channel_lut[3][256];
      for (int c = 0; c < 3; ++c) {
        for (int v = 0; v < 256; ++v) {
          const double x = std::min(1.0, frame_gain * channel_gain[c] * v / 255.0);
          channel_lut[c][v] = cv::saturate_cast<uint8_t>(255.0 * std::pow(x, gamma));
        }
      }
      for (size_t k = 0; k < static_cast<size_t>(crop) * crop * 3; ++k)
        img[k] = channel_lut[k % 3][img[k]];
    }
  }
  if (flip && geometry.intrinsics) {
    for (float* depth : {geometry.prev_depth, geometry.cur_depth}) {
      cv::Mat m(crop, crop, CV_32FC1, depth);
      cv::flip(m, m, 1);
    }
    geometry.intrinsics[2] = static_cast<float>(crop - 1) - geometry.intrinsics[2];
  }
}

}  // namespace

void PairDataset::Load(size_t i, uint64_t aug_seed, uint8_t* prev_rgb, uint8_t* cur_rgb,
                       const PairGeometry& geometry) const {
  const size_t frame_bytes = static_cast<size_t>(options_.crop) * options_.crop * 3;
  const size_t depth_count = static_cast<size_t>(options_.crop) * options_.crop;
  const bool with_depth = loads_depth() && geometry.intrinsics != nullptr;
  auto readers = impl_->Borrow(sources_.size());
  struct ReturnGuard {
    Impl* impl;
    std::unique_ptr<Impl::ReaderSet>* set;
    ~ReturnGuard() { impl->Return(std::move(*set)); }
  } guard{impl_.get(), &readers};

  // Frame (and, with depth, its depth crop) from the cache or decoded and cached.
  auto fetch = [&](int source, int frame, uint8_t* out, float* depth_out) {
    {
      std::lock_guard<std::mutex> lock(impl_->cache_mutex);
      auto it = impl_->cache.find({source, frame});
      if (it != impl_->cache.end() && (!depth_out || !it->second.depth.empty())) {
        std::memcpy(out, it->second.rgb.data(), frame_bytes);
        if (depth_out) std::memcpy(depth_out, it->second.depth.data(), depth_count * sizeof(float));
        return;
      }
    }
    auto& reader = (*readers)[source];
    if (!reader) reader = std::make_unique<io::Sequence>(io::Sequence::Open(sources_[source]));
    PrepareFrame(*reader, frame, options_, out);
    if (depth_out) PrepareDepth(*reader, frame, options_, depth_out);
    const size_t bytes = frame_bytes + (depth_out ? depth_count * sizeof(float) : 0);
    std::lock_guard<std::mutex> lock(impl_->cache_mutex);
    if (impl_->cache_bytes + bytes <= impl_->cache_budget && !impl_->cache.count({source, frame})) {
      Impl::CachedFrame cached{std::vector<uint8_t>(out, out + frame_bytes), {}};
      if (depth_out) cached.depth.assign(depth_out, depth_out + depth_count);
      impl_->cache.emplace(std::make_pair(source, frame), std::move(cached));
      impl_->cache_bytes += bytes;
    }
  };

  // Under `skip`, an unreadable pair is replaced by the next readable one (deterministically).
  const size_t attempts =
      options_.bad_frames == BadFrames::kSkip ? std::min<size_t>(pairs_.size(), 64) : 1;
  for (size_t a = 0; a < attempts; ++a) {
    const PairRef& p = pairs_[(i + a) % pairs_.size()];
    try {
      fetch(p.source, p.prev, prev_rgb, with_depth ? geometry.prev_depth : nullptr);
      fetch(p.source, p.cur, cur_rgb, with_depth ? geometry.cur_depth : nullptr);
      if (with_depth)
        std::copy(crop_intrinsics_[p.source].begin(), crop_intrinsics_[p.source].end(),
                  geometry.intrinsics);
      if (options_.augment)
        Augment(aug_seed, options_.crop, options_.color_jitter, prev_rgb, cur_rgb,
                with_depth ? geometry : PairGeometry{});
      return;
    } catch (const Error& e) {
      if (options_.bad_frames != BadFrames::kSkip) throw;
      log::Warn("skipping an unreadable frame (data.bad_frames: skip): ", e.what());
      std::lock_guard<std::mutex> lock(impl_->skipped_mutex);
      impl_->skipped.push_back(e.what());
    }
  }
  throw Error(Str("no readable frame pair near pair ", i, " of '",
                  sources_[pairs_[i].source].string(), "'"));
}

std::vector<int64_t> EpochOrder(size_t size, uint64_t seed, int64_t epoch) {
  std::vector<int64_t> order(size);
  std::iota(order.begin(), order.end(), 0);
  std::mt19937_64 rng(MixSeed(seed, epoch, 0x5eed));
  // Fisher-Yates with our own index draw: std::shuffle's use of the engine is unspecified.
  for (size_t k = size; k > 1; --k) {
    const size_t j = static_cast<size_t>(rng() % k);
    std::swap(order[k - 1], order[j]);
  }
  return order;
}

// ---------------------------------------------------------------------------------------------

struct PairLoader::Impl {
  const PairDataset& dataset;
  int batch_size, rank, world_size;
  uint64_t seed;
  int64_t batches_per_epoch;

  std::mutex mutex;
  std::condition_variable cv;
  int64_t next_claim;    // next step a worker may start
  int64_t next_consume;  // step Next() returns next
  std::map<int64_t, PairBatch> ready;
  std::exception_ptr error;
  bool stop = false;
  std::vector<std::thread> threads;

  std::mutex order_mutex;
  int64_t order_epoch = -1;
  std::shared_ptr<const std::vector<int64_t>> order;

  Impl(const PairDataset& d, int b, uint64_t s, int64_t start, int r, int w)
      : dataset(d),
        batch_size(b),
        rank(r),
        world_size(w),
        seed(s),
        next_claim(start),
        next_consume(start) {
    batches_per_epoch = static_cast<int64_t>(d.size()) / (static_cast<int64_t>(b) * w);
  }

  std::shared_ptr<const std::vector<int64_t>> Order(int64_t epoch) {
    std::lock_guard<std::mutex> lock(order_mutex);
    if (epoch != order_epoch) {
      order = std::make_shared<const std::vector<int64_t>>(EpochOrder(dataset.size(), seed, epoch));
      order_epoch = epoch;
    }
    return order;
  }

  PairBatch Make(int64_t step) {
    PairBatch batch;
    batch.step = step;
    batch.epoch = step / batches_per_epoch;
    const int64_t in_epoch = step % batches_per_epoch;
    const int crop = dataset.crop();
    batch.batch_size = batch_size;
    batch.height = batch.width = crop;
    const size_t frame_bytes = static_cast<size_t>(crop) * crop * 3;
    batch.prev.resize(frame_bytes * batch_size);
    batch.cur.resize(frame_bytes * batch_size);
    const size_t depth_count = static_cast<size_t>(crop) * crop;
    if (dataset.loads_depth()) {
      batch.prev_depth.resize(depth_count * batch_size);
      batch.cur_depth.resize(depth_count * batch_size);
      batch.intrinsics.resize(4 * static_cast<size_t>(batch_size));
    }
    const auto epoch_order = Order(batch.epoch);
    for (int k = 0; k < batch_size; ++k) {
      const int64_t slot = (in_epoch * world_size + rank) * batch_size + k;
      const int64_t pair = (*epoch_order)[static_cast<size_t>(slot)];
      batch.pair_ids.push_back(pair);
      PairGeometry geometry;
      if (batch.has_depth())
        geometry = {batch.prev_depth.data() + k * depth_count,
                    batch.cur_depth.data() + k * depth_count, batch.intrinsics.data() + 4 * k};
      dataset.Load(static_cast<size_t>(pair), MixSeed(seed, batch.epoch, pair),
                   batch.prev.data() + k * frame_bytes, batch.cur.data() + k * frame_bytes,
                   geometry);
    }
    return batch;
  }

  void Work() {
    const int prefetch = dataset.options().prefetch;
    for (;;) {
      int64_t step;
      {
        std::unique_lock<std::mutex> lock(mutex);
        cv.wait(lock, [&] { return stop || next_claim < next_consume + prefetch; });
        if (stop) return;
        step = next_claim++;
      }
      try {
        PairBatch batch = Make(step);
        std::lock_guard<std::mutex> lock(mutex);
        ready.emplace(step, std::move(batch));
      } catch (...) {
        std::lock_guard<std::mutex> lock(mutex);
        if (!error) error = std::current_exception();
      }
      cv.notify_all();
    }
  }
};

PairLoader::PairLoader(const PairDataset& dataset, int batch_size, uint64_t seed,
                       int64_t start_step, int rank, int world_size) {
  if (batch_size < 1) throw ConfigError("train.batch_size", "must be >= 1");
  if (world_size < 1 || rank < 0 || rank >= world_size)
    throw Error(Str("invalid rank ", rank, " of world size ", world_size));
  impl_ = std::make_unique<Impl>(dataset, batch_size, seed, start_step, rank, world_size);
  batches_per_epoch_ = impl_->batches_per_epoch;
  if (batches_per_epoch_ < 1)
    throw ConfigError("train.batch_size",
                      Str("batch size ", batch_size, " x ", world_size, " rank(s) exceeds the ",
                          dataset.size(), " training pairs"));
  for (int w = 0; w < dataset.options().workers; ++w)
    impl_->threads.emplace_back([this] { impl_->Work(); });
}

PairLoader::~PairLoader() {
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    impl_->stop = true;
  }
  impl_->cv.notify_all();
  for (auto& t : impl_->threads) t.join();
}

PairBatch PairLoader::Next() {
  if (impl_->threads.empty()) return impl_->Make(impl_->next_consume++);
  std::unique_lock<std::mutex> lock(impl_->mutex);
  const int64_t step = impl_->next_consume;
  impl_->cv.wait(lock, [&] { return impl_->error || impl_->ready.count(step); });
  if (impl_->ready.count(step)) {
    PairBatch batch = std::move(impl_->ready[step]);
    impl_->ready.erase(step);
    ++impl_->next_consume;
    lock.unlock();
    impl_->cv.notify_all();
    return batch;
  }
  std::rethrow_exception(impl_->error);
}

}  // namespace bodyslam::training
