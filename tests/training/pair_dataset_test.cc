#include "bodyslam/training/pair_dataset.h"

#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <set>

#include "bodyslam/io/sequence.h"
#include "bodyslam/io/video.h"
#include "support/test_support.h"

namespace bodyslam::training {
namespace {
namespace fs = std::filesystem;

// A sequence whose frame i is filled with value (i * 7) % 256 in channel B and i in G, so each
// crop identifies its frame.
fs::path MakeSequence(const fs::path& dir, int frames, int width = 64, int height = 48) {
  io::Intrinsics intr;
  intr.width = width;
  intr.height = height;
  intr.fx = intr.fy = 50;
  intr.cx = (width - 1) / 2.0;
  intr.cy = (height - 1) / 2.0;
  io::SequenceWriter writer(dir, intr);
  for (int i = 0; i < frames; ++i) {
    cv::Mat bgr(height, width, CV_8UC3, cv::Scalar((i * 7) % 256, i, 200));
    bgr.at<cv::Vec3b>(0, 0) = cv::Vec3b(1, 2, 3);  // a corner pixel outside any centre crop
    writer.Add(bgr, {}, i / 30.0, std::nullopt);
  }
  writer.Finish();
  return dir;
}

int FrameOf(const uint8_t* rgb) { return rgb[1]; }  // G channel = frame index

DataOptions Small() {
  DataOptions o;
  o.crop = 32;
  o.workers = 2;
  o.prefetch = 3;
  return o;
}

TEST(PairDataset, PairsAndCrops) {
  const fs::path seq = MakeSequence(testing::TempDir() / "seq", 10);
  DataOptions o = Small();
  o.step = 2;
  PairDataset dataset({seq}, o);
  ASSERT_EQ(dataset.size(), 8u);  // (0,2) ... (7,9)
  std::vector<uint8_t> a(32 * 32 * 3), b(32 * 32 * 3);
  dataset.Load(3, 0, a.data(), b.data());
  EXPECT_EQ(FrameOf(a.data()), 3);
  EXPECT_EQ(FrameOf(b.data()), 5);
  EXPECT_EQ(a[0], 200);  // R first: RGB order
  EXPECT_EQ(a[2], (3 * 7) % 256);
}

TEST(PairDataset, StepMaxAndReverseAddPairs) {
  const fs::path seq = MakeSequence(testing::TempDir() / "seq", 10);
  DataOptions o = Small();
  o.step = 1;
  o.step_max = 3;
  o.reverse = true;
  PairDataset dataset({seq}, o);
  // Steps 1, 2, 3 give 9 + 8 + 7 pairs, each also reversed.
  ASSERT_EQ(dataset.size(), 2u * (9 + 8 + 7));
  std::set<std::pair<int, int>> pairs;
  std::vector<uint8_t> a(32 * 32 * 3), b(32 * 32 * 3);
  for (size_t i = 0; i < dataset.size(); ++i) {
    dataset.Load(i, 0, a.data(), b.data());
    pairs.insert({FrameOf(a.data()), FrameOf(b.data())});
  }
  EXPECT_EQ(pairs.size(), dataset.size());  // no pair twice
  EXPECT_TRUE(pairs.count({2, 5}));
  EXPECT_TRUE(pairs.count({5, 2}));   // reversed: the later frame as the previous one
  EXPECT_FALSE(pairs.count({2, 6}));  // step 4 > step_max

  o.step_max = 0;  // step only; reverse off: the original list
  o.reverse = false;
  EXPECT_EQ(PairDataset({seq}, o).size(), 9u);
}

// The key of the ConfigError that o.Check() throws ("" when it does not throw).
std::string CheckedKey(const DataOptions& o) {
  try {
    o.Check();
  } catch (const ConfigError& e) {
    return e.key();
  }
  return "";
}

TEST(PairDataset, StepMaxAndColorJitterAreChecked) {
  DataOptions o = Small();
  o.step = 2;
  o.step_max = 1;
  EXPECT_EQ(CheckedKey(o), "step_max");
  o.step_max = 0;
  o.color_jitter = 0.1;  // without augment
  EXPECT_EQ(CheckedKey(o), "color_jitter");
  o.augment = true;
  EXPECT_EQ(CheckedKey(o), "");
  o.color_jitter = 0.9;
  EXPECT_EQ(CheckedKey(o), "color_jitter");
}

TEST(PairDataset, CropLargerThanFrameIsConfigError) {
  const fs::path seq = MakeSequence(testing::TempDir() / "seq", 4);
  DataOptions o = Small();
  o.crop = 64;  // frames are 64x48
  try {
    PairDataset dataset({seq}, o);
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.key(), "data.crop");
    EXPECT_NE(std::string(e.what()).find("64x48"), std::string::npos) << e.what();
  }
}

TEST(PairDataset, VideoAndFolderMix) {
  const fs::path dir = testing::TempDir();
  const fs::path seq = MakeSequence(dir / "seq", 6);
  {
    io::VideoWriter writer(dir / "clip.mp4", 30, cv::Size(64, 48));
    for (int i = 0; i < 5; ++i) writer.Write(cv::Mat(48, 64, CV_8UC3, cv::Scalar(0, i * 40, 0)));
    writer.Close();
  }
  io::Intrinsics intr;
  intr.width = 64;
  intr.height = 48;
  intr.fx = intr.fy = 50;
  intr.cx = 31.5;
  intr.cy = 23.5;
  io::WriteIntrinsics(dir / "clip.mp4.intrinsics.yaml", intr);
  PairDataset dataset({seq, dir / "clip.mp4"}, Small());
  EXPECT_EQ(dataset.size(), 5u + 4u);
  std::vector<uint8_t> a(32 * 32 * 3), b(32 * 32 * 3);
  dataset.Load(5 + 2, 0, a.data(), b.data());  // video pair (2, 3)
  EXPECT_NEAR(a[1], 80, 12);
  EXPECT_NEAR(b[1], 120, 12);
}

TEST(PairLoader, DeterministicAndResumable) {
  const fs::path seq = MakeSequence(testing::TempDir() / "seq", 25);
  DataOptions o = Small();
  PairDataset dataset({seq}, o);  // 24 pairs; batch 4 -> 6 batches per epoch
  std::vector<std::vector<int64_t>> full;
  {
    PairLoader loader(dataset, 4, 7, 0);
    EXPECT_EQ(loader.batches_per_epoch(), 6);
    for (int s = 0; s < 14; ++s) {
      PairBatch batch = loader.Next();
      EXPECT_EQ(batch.step, s);
      EXPECT_EQ(batch.epoch, s / 6);
      for (int k = 0; k < 4; ++k)
        EXPECT_EQ(FrameOf(batch.prev.data() + k * 32 * 32 * 3),
                  dataset.pair(batch.pair_ids[k]).prev);
      full.push_back(batch.pair_ids);
    }
  }
  // Each epoch visits every pair once.
  std::set<int64_t> epoch0;
  for (int s = 0; s < 6; ++s) epoch0.insert(full[s].begin(), full[s].end());
  EXPECT_EQ(epoch0.size(), 24u);
  EXPECT_NE(full[0], full[6]);  // epochs are shuffled differently

  // Resuming at step 9 with no worker threads gives the same batches.
  DataOptions sync = o;
  sync.workers = 0;
  PairDataset dataset2({seq}, sync);
  PairLoader resumed(dataset2, 4, 7, 9);
  for (int s = 9; s < 14; ++s) EXPECT_EQ(resumed.Next().pair_ids, full[s]) << "step " << s;
}

TEST(PairLoader, RanksSplitTheGlobalBatch) {
  const fs::path seq = MakeSequence(testing::TempDir() / "seq", 17);
  PairDataset dataset({seq}, Small());
  PairLoader r0(dataset, 2, 3, 0, 0, 2), r1(dataset, 2, 3, 0, 1, 2);
  std::set<int64_t> seen;
  for (int s = 0; s < 4; ++s) {
    for (auto id : r0.Next().pair_ids) EXPECT_TRUE(seen.insert(id).second);
    for (auto id : r1.Next().pair_ids) EXPECT_TRUE(seen.insert(id).second);
  }
  EXPECT_EQ(seen.size(), 16u);
}

TEST(PairLoader, BadFrameFailsNamingItOrIsSkipped) {
  const fs::path seq = MakeSequence(testing::TempDir() / "seq", 12);
  {
    std::ofstream corrupt(seq / "rgb" / "000005.png", std::ios::trunc);
    corrupt << "not a png";
  }
  DataOptions o = Small();
  o.cache_mb = 0;
  PairDataset dataset({seq}, o);
  std::vector<uint8_t> a(32 * 32 * 3), b(32 * 32 * 3);
  try {
    dataset.Load(4, 0, a.data(), b.data());  // pair (4, 5)
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("rgb/000005.png"), std::string::npos) << e.what();
  }
  o.bad_frames = BadFrames::kSkip;
  PairDataset skipping({seq}, o);
  skipping.Load(4, 0, a.data(), b.data());  // falls through to (5,6) -> bad, then (6, 7)
  EXPECT_EQ(FrameOf(a.data()), 6);
  ASSERT_FALSE(skipping.skipped().empty());
  EXPECT_NE(skipping.skipped()[0].find("rgb/000005.png"), std::string::npos);
}

TEST(PairLoader, AugmentationIsSeededAndSharedByThePair) {
  const fs::path seq = MakeSequence(testing::TempDir() / "seq", 6);
  DataOptions o = Small();
  o.augment = true;
  PairDataset dataset({seq}, o);
  std::vector<uint8_t> a1(32 * 32 * 3), b1(32 * 32 * 3), a2(32 * 32 * 3), b2(32 * 32 * 3);
  dataset.Load(1, 42, a1.data(), b1.data());
  dataset.Load(1, 42, a2.data(), b2.data());
  EXPECT_EQ(a1, a2);
  EXPECT_EQ(b1, b2);
  bool differs = false;
  for (uint64_t seed = 0; seed < 8 && !differs; ++seed) {
    dataset.Load(1, seed, a2.data(), b2.data());
    differs = a1 != a2;
  }
  EXPECT_TRUE(differs);
}

// Colour jitter changes the channels of a pair by a shared gain and gamma and each frame by its
// own gain; without it the earlier augmentation is reproduced exactly.
TEST(PairLoader, ColorJitterGivesEachFrameItsOwnGain) {
  const fs::path seq = MakeSequence(testing::TempDir() / "seq", 6);
  DataOptions o = Small();
  o.augment = true;
  PairDataset plain({seq}, o);
  o.color_jitter = 0.3;
  PairDataset jittered({seq}, o);
  std::vector<uint8_t> a(32 * 32 * 3), b(32 * 32 * 3), ja(32 * 32 * 3), jb(32 * 32 * 3);
  int changed = 0, frame_gains_differ = 0;
  for (uint64_t seed = 0; seed < 16; ++seed) {
    plain.Load(1, seed, a.data(), b.data());
    jittered.Load(1, seed, ja.data(), jb.data());
    changed += a != ja;
    // Channel R holds 200 in both frames before jitter: a per-frame gain separates them.
    frame_gains_differ += std::abs(int(ja[0]) - int(jb[0])) > std::abs(int(a[0]) - int(b[0]));
  }
  EXPECT_GE(changed, 14);
  EXPECT_GE(frame_gains_differ, 8);
  o.color_jitter = 0;
  PairDataset again({seq}, o);
  again.Load(1, 5, ja.data(), jb.data());
  plain.Load(1, 5, a.data(), b.data());
  EXPECT_EQ(a, ja);
  EXPECT_EQ(b, jb);
}

}  // namespace
}  // namespace bodyslam::training

namespace bodyslam::training {
namespace {

// Frames whose depth is 0.01 * (1 + x + 100 * frame) at column x (a ramp that tells the frame and
// the column), 0 in the first column (no depth), at 80x60 with an off-centre principal point.
fs::path MakeDepthSequence(const fs::path& dir, int frames) {
  io::Intrinsics intr;
  intr.width = 80;
  intr.height = 60;
  intr.fx = 60;
  intr.fy = 55;
  intr.cx = 41.0;
  intr.cy = 28.0;
  intr.depth_unit_m = 1e-5;
  io::SequenceWriter writer(dir, intr);
  for (int i = 0; i < frames; ++i) {
    cv::Mat bgr(60, 80, CV_8UC3, cv::Scalar(10, i, 200));
    cv::Mat depth(60, 80, CV_32FC1);
    for (int y = 0; y < 60; ++y)
      for (int x = 0; x < 80; ++x)
        depth.at<float>(y, x) = x == 0 ? 0.f : 0.01f * (1 + x + 100 * i) / 100.f;
    writer.Add(bgr, depth, i / 30.0, std::nullopt);
  }
  writer.Finish();
  return dir;
}

TEST(PairDataset, DepthAndIntrinsicsOfTheCrops) {
  const fs::path seq = MakeDepthSequence(testing::TempDir() / "seq", 4);
  DataOptions o = Small();
  o.depth = DataDepth::kSequence;
  o.crop = 40;
  o.resize_shorter = 0;
  PairDataset dataset({seq}, o);
  std::vector<uint8_t> a(40 * 40 * 3), b(40 * 40 * 3);
  std::vector<float> da(40 * 40), db(40 * 40), k(4);
  dataset.Load(1, 0, a.data(), b.data(), {da.data(), db.data(), k.data()});
  // The crop starts at x 20, y 10: the principal point shifts by that, the focal lengths stay.
  EXPECT_FLOAT_EQ(k[0], 60.f);
  EXPECT_FLOAT_EQ(k[1], 55.f);
  EXPECT_FLOAT_EQ(k[2], 21.f);
  EXPECT_FLOAT_EQ(k[3], 18.f);
  // Depth of frame 1 (prev) and 2 (cur) at crop column 3 = frame column 23 (1e-5 m PNG units).
  EXPECT_NEAR(da[5 * 40 + 3], 0.01 * (24 + 100) / 100.0, 2e-5);
  EXPECT_NEAR(db[5 * 40 + 3], 0.01 * (24 + 200) / 100.0, 2e-5);

  // Resized to half (shorter side 30): fx, fy halve, c -> (c + 0.5) / 2 - 0.5 - offset, and the
  // depth is the area average of 2x2 pixels (column 0 has none: its block has no depth).
  o.resize_shorter = 30;
  o.crop = 30;
  PairDataset half({seq}, o);
  std::vector<float> hda(30 * 30), hdb(30 * 30), hk(4);
  std::vector<uint8_t> ha(30 * 30 * 3), hb(30 * 30 * 3);
  half.Load(0, 0, ha.data(), hb.data(), {hda.data(), hdb.data(), hk.data()});
  EXPECT_FLOAT_EQ(hk[0], 30.f);
  EXPECT_FLOAT_EQ(hk[1], 27.5f);
  EXPECT_FLOAT_EQ(hk[2], (41.0f + 0.5f) / 2 - 0.5f - 5);  // 40x30 frame, crop at x 5
  EXPECT_FLOAT_EQ(hk[3], (28.0f + 0.5f) / 2 - 0.5f);
  // Crop column 1 = resized column 6 = frame columns 12 and 13.
  EXPECT_NEAR(hda[4 * 30 + 1], 0.01 * (12.5 + 1) / 100.0, 2e-5);

  // A flip mirrors the depth and the principal point with the frames.
  o.resize_shorter = 0;
  o.crop = 40;
  o.augment = true;
  PairDataset flipped({seq}, o);
  for (uint64_t seed = 0; seed < 8; ++seed) {
    flipped.Load(1, seed, a.data(), b.data(), {da.data(), db.data(), k.data()});
    if (k[2] == 21.f) continue;  // not flipped with this seed
    EXPECT_FLOAT_EQ(k[2], 39.f - 21.f);
    EXPECT_NEAR(da[5 * 40 + 36], 0.01 * (24 + 100) / 100.0, 2e-5);  // column 3 mirrored
    return;
  }
  ADD_FAILURE() << "no seed of 8 flipped the pair";
}

TEST(PairDataset, DepthWithoutDepthMapsIsAConfigError) {
  const fs::path seq = MakeSequence(testing::TempDir() / "seq", 4);
  DataOptions o = Small();
  o.depth = DataDepth::kSequence;
  try {
    PairDataset dataset({seq}, o);
    FAIL() << "expected a ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.key(), "data.depth");
    EXPECT_NE(std::string(e.what()).find("depth/"), std::string::npos);
  }
}

}  // namespace
}  // namespace bodyslam::training
