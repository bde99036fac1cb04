#include "bodyslam/eval/statistics.h"

#include <algorithm>
#include <boost/math/distributions/fisher_f.hpp>
#include <boost/math/distributions/normal.hpp>
#include <boost/math/distributions/students_t.hpp>
#include <cmath>
#include <limits>

#include "bodyslam/core/error.h"
#include "bodyslam/eval/error_stats.h"

namespace bodyslam::eval {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double TwoSidedP(double t, double df) {
  if (std::isinf(t)) return 0.0;
  const boost::math::students_t dist(df);
  return 2.0 * boost::math::cdf(boost::math::complement(dist, std::abs(t)));
}

void CheckSamples(const std::vector<double>& a, const std::vector<double>& b, const char* test) {
  if (a.size() < 2 || b.size() < 2) {
    throw Error(
        Str(test, ": needs at least 2 values per sample (got ", a.size(), " and ", b.size(), ")"));
  }
}

// Royston's polynomial: c[0] + c[1] x + ... + c[n-1] x^(n-1) (swilk.c's poly()).
double Poly(const double* c, int n, double x) {
  double result = c[0];
  if (n > 1) {
    double p = x * c[n - 1];
    for (int j = n - 2; j > 0; --j) p = (p + c[j]) * x;
    result += p;
  }
  return result;
}

}  // namespace

TTestResult StudentTTest(const std::vector<double>& a, const std::vector<double>& b) {
  CheckSamples(a, b, "Student t-test");
  TTestResult r;
  const double na = a.size(), nb = b.size();
  r.mean_a = Mean(a);
  r.mean_b = Mean(b);
  r.df = na + nb - 2;
  const double pooled = ((na - 1) * SampleVariance(a) + (nb - 1) * SampleVariance(b)) / r.df;
  if (!(pooled > 0)) throw Error("Student t-test: both samples have zero variance");
  r.t = (r.mean_a - r.mean_b) / std::sqrt(pooled * (1.0 / na + 1.0 / nb));
  r.p = TwoSidedP(r.t, r.df);
  return r;
}

TTestResult WelchTTest(const std::vector<double>& a, const std::vector<double>& b) {
  CheckSamples(a, b, "Welch t-test");
  TTestResult r;
  const double na = a.size(), nb = b.size();
  r.mean_a = Mean(a);
  r.mean_b = Mean(b);
  const double va = SampleVariance(a) / na, vb = SampleVariance(b) / nb;
  if (!(va + vb > 0)) throw Error("Welch t-test: both samples have zero variance");
  r.t = (r.mean_a - r.mean_b) / std::sqrt(va + vb);
  r.df = (va + vb) * (va + vb) / (va * va / (na - 1) + vb * vb / (nb - 1));
  r.p = TwoSidedP(r.t, r.df);
  return r;
}

NormalityResult ShapiroWilk(std::vector<double> x) {
  const int n = static_cast<int>(x.size());
  if (n < 3) throw Error(Str("Shapiro-Wilk: needs at least 3 values (got ", n, ")"));
  if (n > 5000) throw Error(Str("Shapiro-Wilk: AS R94 is valid up to n = 5000 (got ", n, ")"));
  std::sort(x.begin(), x.end());
  const double range = x.back() - x.front();
  constexpr double kSmall = 1e-19;
  if (range < kSmall) throw Error("Shapiro-Wilk: all values are equal (zero range)");

  // Royston (1995), AS R94 coefficients.
  static const double g[2] = {-2.273, 0.459};
  static const double c1[6] = {0.0, 0.221157, -0.147981, -2.07119, 4.434685, -2.706056};
  static const double c2[6] = {0.0, 0.042981, -0.293762, -1.752461, 5.682633, -3.582633};
  static const double c3[4] = {0.544, -0.39978, 0.025054, -6.714e-4};
  static const double c4[4] = {1.3822, -0.77857, 0.062767, -0.0020322};
  static const double c5[4] = {-1.5861, -0.31082, -0.083751, 0.0038915};
  static const double c6[3] = {-0.4803, -0.082676, 0.0030302};

  const boost::math::normal standard;
  const int nn2 = n / 2;
  const double an = n;
  std::vector<double> a(nn2 + 1, 0.0);  // 1-based: a[1..nn2], the antisymmetric half
  if (n == 3) {
    a[1] = std::sqrt(0.5);
  } else {
    const double an25 = an + 0.25;
    double summ2 = 0;
    std::vector<double> m(nn2 + 1);
    for (int i = 1; i <= nn2; ++i) {
      m[i] = boost::math::quantile(standard, (i - 0.375) / an25);
      summ2 += m[i] * m[i];
    }
    summ2 *= 2.0;
    const double ssumm2 = std::sqrt(summ2);
    const double rsn = 1.0 / std::sqrt(an);
    const double a1 = Poly(c1, 6, rsn) - m[1] / ssumm2;
    int i1;
    double fac;
    if (n > 5) {
      i1 = 3;
      const double a2 = -m[2] / ssumm2 + Poly(c2, 6, rsn);
      fac = std::sqrt((summ2 - 2.0 * m[1] * m[1] - 2.0 * m[2] * m[2]) /
                      (1.0 - 2.0 * a1 * a1 - 2.0 * a2 * a2));
      a[2] = a2;
    } else {
      i1 = 2;
      fac = std::sqrt((summ2 - 2.0 * m[1] * m[1]) / (1.0 - 2.0 * a1 * a1));
    }
    a[1] = a1;
    for (int i = i1; i <= nn2; ++i) a[i] = -m[i] / fac;
  }

  // W as the squared correlation between the ordered sample (scaled by its range) and the full
  // antisymmetric coefficient vector (-a[1], -a[2], ..., 0, ..., a[2], a[1]).
  std::vector<double> coef(n, 0.0);
  for (int i = 0; i < n; ++i) {
    const int j = n - 1 - i;
    if (i < j)
      coef[i] = -a[1 + i];
    else if (i > j)
      coef[i] = a[1 + j];
  }
  double sa = 0, sx = 0;
  for (int i = 0; i < n; ++i) {
    sa += coef[i];
    sx += x[i] / range;
  }
  sa /= n;
  sx /= n;
  double ssa = 0, ssx = 0, sax = 0;
  for (int i = 0; i < n; ++i) {
    const double asa = coef[i] - sa;
    const double xsx = x[i] / range - sx;
    ssa += asa * asa;
    ssx += xsx * xsx;
    sax += asa * xsx;
  }
  const double ssassx = std::sqrt(ssa * ssx);
  const double w1 = (ssassx - sax) * (ssassx + sax) / (ssa * ssx);  // 1 - W without cancellation
  NormalityResult r;
  r.w = 1.0 - w1;

  if (n == 3) {
    constexpr double kPi6 = 6.0 / M_PI;
    const double stqr = std::asin(std::sqrt(0.75));  // pi / 3
    r.p = std::max(0.0, kPi6 * (std::asin(std::sqrt(r.w)) - stqr));
    return r;
  }
  double y = std::log(w1);
  const double xx = std::log(an);
  double mean, sd;
  if (n <= 11) {
    const double gamma = Poly(g, 2, an);
    if (y >= gamma) {
      r.p = 1e-99;  // swilk's "obvious" value
      return r;
    }
    y = -std::log(gamma - y);
    mean = Poly(c3, 4, an);
    sd = std::exp(Poly(c4, 4, an));
  } else {
    mean = Poly(c5, 4, xx);
    sd = std::exp(Poly(c6, 3, xx));
  }
  r.p = boost::math::cdf(boost::math::complement(boost::math::normal(mean, sd), y));
  return r;
}

LeveneResult Levene(const std::vector<std::vector<double>>& groups, LeveneCenter center) {
  const size_t k = groups.size();
  if (k < 2) throw Error("Levene test: needs at least 2 groups");
  std::vector<std::vector<double>> z(k);
  double n_total = 0;
  for (size_t g = 0; g < k; ++g) {
    if (groups[g].size() < 2) throw Error("Levene test: every group needs at least 2 values");
    const double c = center == LeveneCenter::kMean ? Mean(groups[g]) : Quantile(groups[g], 0.5);
    for (double v : groups[g]) z[g].push_back(std::abs(v - c));
    n_total += groups[g].size();
  }
  double z_all = 0;
  std::vector<double> z_mean(k);
  for (size_t g = 0; g < k; ++g) {
    z_mean[g] = Mean(z[g]);
    z_all += z_mean[g] * z[g].size();
  }
  z_all /= n_total;
  double between = 0, within = 0;
  for (size_t g = 0; g < k; ++g) {
    between += z[g].size() * (z_mean[g] - z_all) * (z_mean[g] - z_all);
    for (double v : z[g]) within += (v - z_mean[g]) * (v - z_mean[g]);
  }
  LeveneResult r;
  r.df1 = static_cast<double>(k - 1);
  r.df2 = n_total - static_cast<double>(k);
  if (!(within > 0)) throw Error("Levene test: zero spread within every group");
  r.w = (r.df2 / r.df1) * between / within;
  r.p = boost::math::cdf(boost::math::complement(boost::math::fisher_f(r.df1, r.df2), r.w));
  return r;
}

PairwiseTests ComparePair(const std::string& label_a, const std::vector<double>& a,
                          const std::string& label_b, const std::vector<double>& b) {
  PairwiseTests t;
  t.a = label_a;
  t.b = label_b;
  auto safe = [](auto fn, auto fallback) {
    try {
      return fn();
    } catch (const Error&) {
      return fallback;
    }
  };
  TTestResult nan_t;
  nan_t.t = nan_t.df = nan_t.p = kNaN;
  t.student = safe([&] { return StudentTTest(a, b); }, nan_t);
  t.welch = safe([&] { return WelchTTest(a, b); }, nan_t);
  const NormalityResult nan_n{kNaN, kNaN};
  t.normal_a = safe([&] { return ShapiroWilk(a); }, nan_n);
  t.normal_b = safe([&] { return ShapiroWilk(b); }, nan_n);
  LeveneResult nan_l;
  nan_l.w = nan_l.df1 = nan_l.df2 = nan_l.p = kNaN;
  t.levene_mean = safe([&] { return Levene({a, b}, LeveneCenter::kMean); }, nan_l);
  t.levene_median = safe([&] { return Levene({a, b}, LeveneCenter::kMedian); }, nan_l);
  return t;
}

}  // namespace bodyslam::eval
