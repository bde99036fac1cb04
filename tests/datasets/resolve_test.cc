// `--sequence kind:DIR` specs for infer/eval: converted once into the scratch folder and reused;
// plain paths pass through; a dataset folder given as a plain path is detected.
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include "bodyslam/core/error.h"
#include "bodyslam/datasets/datasets.h"
#include "bodyslam/io/sequence.h"
#include "support/test_support.h"
#include "test_data.h"

namespace bodyslam {
namespace {

namespace fs = std::filesystem;

fs::path MakeHamlyn(const fs::path& dir) {
  fs::create_directories(dir / "color");
  fs::create_directories(dir / "depth");
  for (int i = 0; i < 2; ++i) {
    cv::imwrite((dir / "color" / Str("000000000", i, ".png")).string(),
                testing::Pattern(16, 12, i));
    cv::imwrite((dir / "depth" / Str("000000000", i, ".png")).string(),
                cv::Mat(12, 16, CV_16UC1, cv::Scalar(40 + i)));
  }
  testing::WriteText(dir / "intrinsics.txt", "20 0 7.5\n0 20 5.5\n0 0 1\n");
  return dir;
}

TEST(ResolveSequenceSpec, KindPrefixConvertsOnceAndReuses) {
  const fs::path src = MakeHamlyn(testing::TempDir("resolve") / "rectified01");
  const fs::path scratch = testing::TempDir("resolve_scratch");
  const fs::path seq = datasets::ResolveSequenceSpec("hamlyn:" + src.string(), scratch);
  EXPECT_EQ(seq.parent_path(), scratch);
  ASSERT_TRUE(fs::is_regular_file(seq / "intrinsics.yaml"));
  const io::Sequence s = io::Sequence::Open(seq);
  EXPECT_EQ(s.size(), 2u);
  EXPECT_NEAR(s.Depth(1).at<float>(3, 3), 0.041, 1e-7);
  const auto stamp = fs::last_write_time(seq / "intrinsics.yaml");
  EXPECT_EQ(datasets::ResolveSequenceSpec("HAMLYN:" + src.string(), scratch), seq);
  EXPECT_EQ(fs::last_write_time(seq / "intrinsics.yaml"), stamp);  // reused, not rewritten
  // Different options: a different folder.
  datasets::ConvertOptions options;
  options.max_frames = 1;
  const fs::path one = datasets::ResolveSequenceSpec("hamlyn:" + src.string(), scratch, options);
  EXPECT_NE(one, seq);
  EXPECT_EQ(io::Sequence::Open(one).size(), 1u);
}

TEST(ResolveSequenceSpec, PlainPathsPassThroughAndLayoutsAreDetected) {
  const fs::path scratch = testing::TempDir("resolve_plain");
  EXPECT_EQ(datasets::ResolveSequenceSpec("/no/such/video.mp4", scratch),
            fs::path("/no/such/video.mp4"));
  EXPECT_EQ(datasets::ResolveSequenceSpec("weird:name", scratch), fs::path("weird:name"));
  const fs::path src = MakeHamlyn(testing::TempDir("resolve_detect") / "rectified02");
  const fs::path seq = datasets::ResolveSequenceSpec(src.string(), scratch);
  EXPECT_NE(seq, src);
  EXPECT_EQ(io::Sequence::Open(seq).size(), 2u);
  // A converted sequence is itself a plain sequence folder.
  EXPECT_EQ(datasets::ResolveSequenceSpec(seq.string(), scratch), seq);
  EXPECT_THROW(datasets::ResolveSequenceSpec("c3vd:/no/such/folder", scratch), Error);
}

TEST(ConvertDataset, RefusesAnOutputInsideTheInput) {
  const fs::path src = MakeHamlyn(testing::TempDir("inside") / "rectified03");
  EXPECT_THROW(datasets::ConvertDataset(datasets::DatasetKind::kHamlyn, src, src / "seq", {}),
               UsageError);
}

}  // namespace
}  // namespace bodyslam
