#include "bodyslam/eval/error_stats.h"

#include <algorithm>
#include <cmath>

#include "bodyslam/core/error.h"

namespace bodyslam::eval {

double Mean(const std::vector<double>& values) {
  if (values.empty()) return 0.0;
  double sum = 0;
  for (double v : values) sum += v;
  return sum / static_cast<double>(values.size());
}

double SampleVariance(const std::vector<double>& values) {
  if (values.size() < 2) return 0.0;
  const double m = Mean(values);
  double ss = 0;
  for (double v : values) ss += (v - m) * (v - m);
  return ss / static_cast<double>(values.size() - 1);
}

double Quantile(std::vector<double> values, double q) {
  if (values.empty()) throw Error("Quantile: empty sample");
  if (!(q >= 0.0 && q <= 1.0)) throw Error(Str("Quantile: q = ", q, " is outside [0, 1]"));
  std::sort(values.begin(), values.end());
  const double pos = q * static_cast<double>(values.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(pos));
  const size_t hi = std::min(lo + 1, values.size() - 1);
  const double frac = pos - static_cast<double>(lo);
  return values[lo] + frac * (values[hi] - values[lo]);
}

ErrorStats ComputeStats(const std::vector<double>& errors) {
  if (errors.empty()) throw Error("error statistics: no errors to summarise (0 pairs)");
  ErrorStats s;
  s.n = errors.size();
  double sum = 0, sse = 0;
  s.min = errors.front();
  s.max = errors.front();
  for (double e : errors) {
    if (!std::isfinite(e)) throw Error("error statistics: a non-finite error value");
    sum += e;
    sse += e * e;
    s.min = std::min(s.min, e);
    s.max = std::max(s.max, e);
  }
  const double n = static_cast<double>(s.n);
  s.mean = sum / n;
  s.sse = sse;
  s.rmse = std::sqrt(sse / n);
  double ss = 0;
  for (double e : errors) ss += (e - s.mean) * (e - s.mean);
  s.std = std::sqrt(ss / n);
  std::vector<double> sorted = errors;
  std::sort(sorted.begin(), sorted.end());
  const size_t mid = s.n / 2;
  s.median = (s.n % 2 == 1) ? sorted[mid] : 0.5 * (sorted[mid - 1] + sorted[mid]);
  return s;
}

}  // namespace bodyslam::eval
