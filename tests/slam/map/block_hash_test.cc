#include "bodyslam/slam/map/block_hash.h"

#include <gtest/gtest.h>

#include <random>
#include <unordered_map>

namespace bodyslam::slam {
namespace {

TEST(BlockHash, PackUnpackRoundTripsNegativeCoordinates) {
  for (const Eigen::Vector3i c : {Eigen::Vector3i(0, 0, 0), Eigen::Vector3i(-1, 2, -3),
                                  Eigen::Vector3i((1 << 20) - 1, -(1 << 20), 12345)}) {
    EXPECT_EQ(UnpackBlockKey(PackBlockKey(c)), c);
  }
  EXPECT_NE(PackBlockKey(Eigen::Vector3i(-1, 0, 0)), PackBlockKey(Eigen::Vector3i(0, -1, 0)));
}

TEST(BlockHash, MatchesUnorderedMapUnderRandomInsertAndErase) {
  BlockHash hash;
  std::unordered_map<uint64_t, int32_t> reference;
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> coord(-20, 20), op(0, 2);
  for (int i = 0; i < 60000; ++i) {
    const uint64_t key = PackBlockKey(Eigen::Vector3i(coord(rng), coord(rng), coord(rng)));
    if (op(rng) < 2) {
      const auto [value, inserted] = hash.Insert(key, i);
      const auto [it, ref_inserted] = reference.emplace(key, i);
      ASSERT_EQ(inserted, ref_inserted);
      ASSERT_EQ(value, it->second);
    } else {
      hash.Erase(key);
      reference.erase(key);
    }
    ASSERT_EQ(hash.size(), reference.size());
  }
  for (int x = -20; x <= 20; ++x) {
    for (int y = -20; y <= 20; ++y) {
      for (int z = -20; z <= 20; ++z) {
        const uint64_t key = PackBlockKey(Eigen::Vector3i(x, y, z));
        const auto it = reference.find(key);
        ASSERT_EQ(hash.Find(key), it == reference.end() ? BlockHash::kNone : it->second);
      }
    }
  }
}

}  // namespace
}  // namespace bodyslam::slam
