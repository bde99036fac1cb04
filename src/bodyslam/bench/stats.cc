#include "bodyslam/bench/stats.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "bodyslam/core/error.h"

namespace bodyslam::bench {

double Quantile(std::vector<double> samples, double q) {
  if (samples.empty()) throw Error("bench: quantile of an empty sample");
  if (!(q >= 0 && q <= 1)) throw Error(Str("bench: quantile ", q, " outside [0, 1]"));
  std::sort(samples.begin(), samples.end());
  const double position = q * static_cast<double>(samples.size() - 1);
  const size_t lower = static_cast<size_t>(std::floor(position));
  const size_t upper = std::min(lower + 1, samples.size() - 1);
  const double fraction = position - static_cast<double>(lower);
  return samples[lower] + fraction * (samples[upper] - samples[lower]);
}

SampleStats Summarize(const std::vector<double>& samples) {
  if (samples.empty()) throw Error("bench: no samples to summarise");
  for (double s : samples)
    if (!std::isfinite(s)) throw Error(Str("bench: non-finite sample ", s));
  SampleStats stats;
  stats.n = static_cast<int64_t>(samples.size());
  stats.median = Quantile(samples, 0.5);
  stats.q1 = Quantile(samples, 0.25);
  stats.q3 = Quantile(samples, 0.75);
  const auto [lo, hi] = std::minmax_element(samples.begin(), samples.end());
  stats.min = *lo;
  stats.max = *hi;
  stats.mean = std::accumulate(samples.begin(), samples.end(), 0.0) / samples.size();
  return stats;
}

nlohmann::ordered_json StatsJson(const std::vector<double>& samples) {
  const SampleStats s = Summarize(samples);
  nlohmann::ordered_json j;
  j["median"] = s.median;
  j["min"] = s.min;
  j["max"] = s.max;
  j["q1"] = s.q1;
  j["q3"] = s.q3;
  j["mean"] = s.mean;
  j["n"] = s.n;
  j["samples"] = samples;
  return j;
}

std::vector<double> Map(const std::vector<double>& samples, double (*f)(double, double),
                        double arg) {
  std::vector<double> out;
  out.reserve(samples.size());
  for (double s : samples) out.push_back(f(s, arg));
  return out;
}

}  // namespace bodyslam::bench
