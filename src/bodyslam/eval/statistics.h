// Hypothesis tests for comparing error samples (per sequence or per frame), as in the paper's
// tables. Distributions from Boost.Math; the algorithms are the standard ones named below, and
// each is tested against published / independently computed values.
#pragma once

#include <string>
#include <vector>

namespace bodyslam::eval {

struct TTestResult {
  double t = 0;   // (mean(a) - mean(b)) / standard error
  double df = 0;  // degrees of freedom
  double p = 1;   // two-sided p-value
  double mean_a = 0, mean_b = 0;
};

// Student's two-sample t-test with pooled variance (equal variances assumed); df = na + nb - 2.
// Same as scipy.stats.ttest_ind(a, b, equal_var=True). Needs >= 2 values per sample and a
// non-zero pooled variance; otherwise Error.
TTestResult StudentTTest(const std::vector<double>& a, const std::vector<double>& b);
// Welch's unequal-variances t-test with the Welch-Satterthwaite df (scipy equal_var=False).
TTestResult WelchTTest(const std::vector<double>& a, const std::vector<double>& b);

struct NormalityResult {
  double w = 0;  // Shapiro-Wilk W
  double p = 1;
};
// Shapiro-Wilk test with Royston's (1995) algorithm AS R94 (the swilk routine of R and scipy):
// coefficients from Royston's polynomial approximations, W as the squared correlation of the
// ordered sample with them, p from Royston's normalising transformations (exact for n = 3).
// 3 <= n <= 5000; a sample with zero range throws Error.
NormalityResult ShapiroWilk(std::vector<double> x);

struct LeveneResult {
  double w = 0;  // the statistic, F-distributed under H0
  double df1 = 0, df2 = 0;
  double p = 1;
};
// Levene's test of equal variances over k >= 2 groups: ANOVA on |x - centre of its group|, with
// centre = mean (Levene 1960) or median (Brown-Forsythe 1974; scipy.stats.levene's default).
enum class LeveneCenter { kMean, kMedian };
LeveneResult Levene(const std::vector<std::vector<double>>& groups, LeveneCenter center);

// All tests between two samples, for the comparison table.
struct PairwiseTests {
  std::string a, b;  // labels
  TTestResult student, welch;
  NormalityResult normal_a, normal_b;  // Shapiro-Wilk (w = p = NaN when n < 3 or zero range)
  LeveneResult levene_mean, levene_median;
};
PairwiseTests ComparePair(const std::string& label_a, const std::vector<double>& a,
                          const std::string& label_b, const std::vector<double>& b);

}  // namespace bodyslam::eval
