#include "bodyslam/bench/stats.h"

#include <gtest/gtest.h>

#include <cmath>

#include "bodyslam/core/error.h"

namespace bodyslam::bench {
namespace {

TEST(Stats, MedianOfOddAndEvenSamples) {
  EXPECT_DOUBLE_EQ(Summarize({5, 1, 3}).median, 3.0);
  EXPECT_DOUBLE_EQ(Summarize({4, 1, 3, 2}).median, 2.5);  // mean of the middle two
  EXPECT_DOUBLE_EQ(Summarize({7}).median, 7.0);
}

TEST(Stats, QuartilesInterpolateLikeNumpy) {
  // numpy.quantile([1, 2, 3, 4, 10], [0.25, 0.75]) = [2, 4]; of [1, 2, 3, 4]: [1.75, 3.25].
  const SampleStats a = Summarize({10, 1, 4, 2, 3});
  EXPECT_DOUBLE_EQ(a.q1, 2.0);
  EXPECT_DOUBLE_EQ(a.q3, 4.0);
  EXPECT_DOUBLE_EQ(a.min, 1.0);
  EXPECT_DOUBLE_EQ(a.max, 10.0);
  EXPECT_DOUBLE_EQ(a.mean, 4.0);
  EXPECT_EQ(a.n, 5);
  const SampleStats b = Summarize({4, 3, 2, 1});
  EXPECT_DOUBLE_EQ(b.q1, 1.75);
  EXPECT_DOUBLE_EQ(b.q3, 3.25);
  EXPECT_DOUBLE_EQ(Quantile({1, 2, 3, 4}, 0.95), 3.85);
}

TEST(Stats, RejectsEmptyAndNonFiniteSamples) {
  EXPECT_THROW(Summarize({}), Error);
  EXPECT_THROW(Summarize({1.0, std::nan("")}), Error);
  EXPECT_THROW(Quantile({1.0}, 1.5), Error);
}

TEST(Stats, JsonCarriesSpreadAndSamples) {
  const auto j = StatsJson({3, 1, 2});
  EXPECT_DOUBLE_EQ(j.at("median").get<double>(), 2.0);
  EXPECT_DOUBLE_EQ(j.at("min").get<double>(), 1.0);
  EXPECT_DOUBLE_EQ(j.at("max").get<double>(), 3.0);
  EXPECT_EQ(j.at("samples").size(), 3u);
  EXPECT_EQ(j.at("samples")[0].get<double>(), 3.0);  // in the order measured
}

}  // namespace
}  // namespace bodyslam::bench
