// A flat open-addressing hash map from a block coordinate to an int32 slot (internal to the map
// module). Linear probing with backward-shift deletion; power-of-two capacity, load <= 1/2.
// Block coordinates are packed into 64 bits (21 bits per axis, +-2^20 blocks: +-8 km at 8 mm).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cstdint>
#include <utility>
#include <vector>

namespace bodyslam::slam {

inline uint64_t PackBlockKey(const Eigen::Vector3i& b) {
  constexpr uint64_t kMask = (uint64_t{1} << 21) - 1;
  return (uint64_t(uint32_t(b.x())) & kMask) | ((uint64_t(uint32_t(b.y())) & kMask) << 21) |
         ((uint64_t(uint32_t(b.z())) & kMask) << 42);
}

inline Eigen::Vector3i UnpackBlockKey(uint64_t key) {
  constexpr uint64_t kMask = (uint64_t{1} << 21) - 1;
  auto axis = [](uint64_t bits) { return int32_t(uint32_t(bits) << 11) >> 11; };  // sign-extend
  return Eigen::Vector3i(axis(key & kMask), axis((key >> 21) & kMask), axis((key >> 42) & kMask));
}

class BlockHash {
 public:
  static constexpr int32_t kNone = -1;

  BlockHash() { Rehash(1024); }

  size_t size() const { return size_; }
  size_t capacity() const { return keys_.size(); }

  int32_t Find(uint64_t key) const {
    for (size_t i = Slot(key);; i = (i + 1) & mask_) {
      if (keys_[i] == key) return values_[i];
      if (keys_[i] == kEmpty) return kNone;
    }
  }

  // Inserts key -> value when absent; returns the stored value and whether it was inserted.
  std::pair<int32_t, bool> Insert(uint64_t key, int32_t value) {
    if (2 * (size_ + 1) > keys_.size()) Rehash(2 * keys_.size());
    for (size_t i = Slot(key);; i = (i + 1) & mask_) {
      if (keys_[i] == key) return {values_[i], false};
      if (keys_[i] == kEmpty) {
        keys_[i] = key;
        values_[i] = value;
        ++size_;
        return {value, true};
      }
    }
  }

  // Changes the value of a present key.
  void Assign(uint64_t key, int32_t value) {
    for (size_t i = Slot(key);; i = (i + 1) & mask_) {
      if (keys_[i] == key) {
        values_[i] = value;
        return;
      }
      if (keys_[i] == kEmpty) return;
    }
  }

  void Erase(uint64_t key) {
    size_t i = Slot(key);
    for (;; i = (i + 1) & mask_) {
      if (keys_[i] == kEmpty) return;
      if (keys_[i] == key) break;
    }
    // Backward-shift: move later entries of the probe run into the hole.
    size_t hole = i;
    for (size_t j = (i + 1) & mask_; keys_[j] != kEmpty; j = (j + 1) & mask_) {
      const size_t home = Slot(keys_[j]);
      // Entry j may fill the hole when its home is not cyclically in (hole, j].
      const bool movable = hole <= j ? (home <= hole || home > j) : (home <= hole && home > j);
      if (movable) {
        keys_[hole] = keys_[j];
        values_[hole] = values_[j];
        hole = j;
      }
    }
    keys_[hole] = kEmpty;
    --size_;
  }

  void Clear() {
    std::fill(keys_.begin(), keys_.end(), kEmpty);
    size_ = 0;
  }

  size_t memory_bytes() const { return keys_.size() * (sizeof(uint64_t) + sizeof(int32_t)); }

 private:
  static constexpr uint64_t kEmpty = ~uint64_t{0};  // not a valid packed key (bit 63 unused)

  size_t Slot(uint64_t key) const {
    // splitmix64 finaliser
    key ^= key >> 30;
    key *= 0xbf58476d1ce4e5b9ULL;
    key ^= key >> 27;
    key *= 0x94d049bb133111ebULL;
    key ^= key >> 31;
    return size_t(key) & mask_;
  }

  void Rehash(size_t capacity) {
    std::vector<uint64_t> old_keys = std::move(keys_);
    std::vector<int32_t> old_values = std::move(values_);
    keys_.assign(capacity, kEmpty);
    values_.assign(capacity, kNone);
    mask_ = capacity - 1;
    size_ = 0;
    for (size_t i = 0; i < old_keys.size(); ++i) {
      if (old_keys[i] != kEmpty) Insert(old_keys[i], old_values[i]);
    }
  }

  std::vector<uint64_t> keys_;
  std::vector<int32_t> values_;
  size_t mask_ = 0;
  size_t size_ = 0;
};

}  // namespace bodyslam::slam
