// Hypothesis tests against values computed independently, each source named:
//  [R]     R 4.2.2 (t.test, shapiro.test: double-precision swilk.c), run on this machine.
//  [scipy] scipy 1.10.1 scipy.stats.levene (double precision), run on this machine; the
//          three-group example is the one in scipy's levene documentation, whose printed result
//          is statistic=7.584952754501659, pvalue=0.002431505967249681.
//  [SW65]  Shapiro & Wilk (1965), Biometrika 52, the weights of 11 men: W = 0.79 (printed to
//          2 digits), p < 0.01.
#include "bodyslam/eval/statistics.h"

#include <gtest/gtest.h>

#include <cmath>

#include "bodyslam/core/error.h"

namespace bodyslam::eval {
namespace {

const std::vector<double> kA = {19.8, 20.4, 19.6, 17.8, 18.5, 18.9, 18.3, 18.9, 19.5, 22.0};
const std::vector<double> kB = {28.2, 26.6, 20.1, 23.3, 25.2, 22.1, 17.7, 27.6, 20.6, 13.7,
                                23.2, 17.5, 20.6, 18.0, 23.9, 21.6, 24.3, 20.4, 24.0, 13.2};
constexpr double kTol = 1e-6;

TEST(TTest, StudentMatchesR) {
  const TTestResult r = StudentTTest(kA, kB);  // [R] t.test(a, b, var.equal = TRUE)
  EXPECT_NEAR(r.t, -1.6492045327758182, kTol);
  EXPECT_DOUBLE_EQ(r.df, 28.0);
  EXPECT_NEAR(r.p, 0.1102819732182922, kTol);
}

TEST(TTest, WelchMatchesR) {
  const TTestResult r = WelchTTest(kA, kB);  // [R] t.test(a, b, var.equal = FALSE)
  EXPECT_NEAR(r.t, -2.219240915823623705, kTol);
  EXPECT_NEAR(r.df, 24.496223124201240040, kTol);
  EXPECT_NEAR(r.p, 0.035972271029796797, kTol);
  // Symmetric in the order of the samples (sign of t flips).
  const TTestResult s = WelchTTest(kB, kA);
  EXPECT_NEAR(s.t, -r.t, 1e-12);
  EXPECT_NEAR(s.p, r.p, 1e-12);
}

TEST(TTest, RejectsTooSmallOrConstantSamples) {
  EXPECT_THROW(StudentTTest({1.0}, kB), Error);
  EXPECT_THROW(WelchTTest({2.0, 2.0}, {3.0, 3.0}), Error);
}

TEST(ShapiroWilk, MatchesRAcrossTheSampleSizeBranches) {
  struct Case {
    std::vector<double> x;
    double w, p;
  };
  const std::vector<Case> cases = {
      // [SW65] / [R]: the 11 weights.
      {{148, 154, 158, 160, 161, 162, 166, 170, 182, 195, 236},
       0.7888146948353873533,
       0.0067038140565029254},
      {kA, 0.93350307481930161, 0.48321878771878679},         // n = 10 (n <= 11 branch)
      {kB, 0.96443082058226148, 0.63560472957467318},         // n = 20 (n >= 12 branch)
      {{1, 2, 4}, 0.96428571428571419, 0.63688684502896320},  // n = 3 (exact p)
      {{2.1, 3.4, 1.9, 5.6, 4.4}, 0.93208493960152361, 0.61065590505509537},  // n = 5
      {{0.5, 0.7, 0.8, 0.9, 1.1, 1.3, 1.6, 2.0, 2.6, 3.5, 4.8, 7.1},
       0.814158613832429601,
       0.013634520839120392},  // n = 12, skewed
      // [R] set.seed(1); round(rnorm(40, 10, 2), 3)
      {{8.747,  10.367, 8.329,  13.191, 10.659, 8.359, 10.975, 11.477, 11.152, 9.389,
        13.024, 10.78,  8.758,  5.571,  12.25,  9.91,  9.968,  11.888, 11.642, 11.188,
        11.838, 11.564, 10.149, 6.021,  11.24,  9.888, 9.688,  7.058,  9.044,  10.836,
        12.717, 9.794,  10.775, 9.892,  7.246,  9.17,  9.211,  9.881,  12.2,   11.526},
       0.96251981537192421,
       0.20407052155615218},
  };
  for (const auto& c : cases) {
    const NormalityResult r = ShapiroWilk(c.x);
    EXPECT_NEAR(r.w, c.w, kTol) << "n = " << c.x.size();
    EXPECT_NEAR(r.p, c.p, kTol) << "n = " << c.x.size();
  }
  EXPECT_NEAR(ShapiroWilk(cases[0].x).w, 0.79, 0.005);  // [SW65] as printed
  EXPECT_THROW(ShapiroWilk({1, 2}), Error);
  EXPECT_THROW(ShapiroWilk({3, 3, 3, 3}), Error);
}

TEST(Levene, MeanAndMedianCentredMatchScipy) {
  // [scipy] levene(a, b, center='mean') and center='median'.
  const LeveneResult mean = Levene({kA, kB}, LeveneCenter::kMean);
  EXPECT_NEAR(mean.w, 8.748592501739145, kTol);
  EXPECT_NEAR(mean.p, 0.00623384126928831, kTol);
  EXPECT_DOUBLE_EQ(mean.df1, 1);
  EXPECT_DOUBLE_EQ(mean.df2, 28);
  const LeveneResult median = Levene({kA, kB}, LeveneCenter::kMedian);
  EXPECT_NEAR(median.w, 8.612934136366519, kTol);
  EXPECT_NEAR(median.p, 0.006596677088440808, kTol);
}

TEST(Levene, ThreeGroupsAsInScipysDocumentation) {
  const std::vector<double> a = {8.88, 9.12, 9.04, 8.98, 9.00, 9.08, 9.01, 8.85, 9.06, 8.99};
  const std::vector<double> b = {8.88, 8.95, 9.29, 9.44, 9.15, 9.58, 8.36, 9.18, 8.67, 9.05};
  const std::vector<double> c = {8.95, 9.12, 8.95, 8.85, 9.03, 8.84, 9.07, 8.98, 8.86, 8.98};
  const LeveneResult bf = Levene({a, b, c}, LeveneCenter::kMedian);
  EXPECT_NEAR(bf.w, 7.584952754501659, kTol);
  EXPECT_NEAR(bf.p, 0.002431505967249681, kTol);
  const LeveneResult mean = Levene({a, b, c}, LeveneCenter::kMean);  // [scipy] center='mean'
  EXPECT_NEAR(mean.w, 7.905194483442054, kTol);
  EXPECT_NEAR(mean.p, 0.001983795817472731, kTol);
}

TEST(ComparePair, FillsEveryTestAndNaNForTooSmallSamples) {
  const PairwiseTests t = ComparePair("A", kA, "B", kB);
  EXPECT_NEAR(t.welch.p, 0.035972271029796797, kTol);
  EXPECT_NEAR(t.normal_b.w, 0.96443082058226148, kTol);
  const PairwiseTests tiny = ComparePair("A", {1.0, 2.0}, "B", kB);
  EXPECT_TRUE(std::isnan(tiny.normal_a.w));  // Shapiro-Wilk needs n >= 3
  EXPECT_FALSE(std::isnan(tiny.welch.p));
}

}  // namespace
}  // namespace bodyslam::eval
