// Summary statistics of a sample of errors, as evo prints them (metrics.PE.get_all_statistics).
#pragma once

#include <cstddef>
#include <vector>

namespace bodyslam::eval {

struct ErrorStats {
  double rmse = 0;  // sqrt(mean(e^2))
  double mean = 0;
  double median = 0;  // numpy.median: mean of the two middle values for an even count
  double std = 0;     // population standard deviation (numpy.std, ddof = 0)
  double min = 0;
  double max = 0;
  double sse = 0;  // sum of squared errors
  size_t n = 0;
};

// Statistics of `errors`. Throws bodyslam::Error when `errors` is empty or holds a non-finite
// value.
ErrorStats ComputeStats(const std::vector<double>& errors);

// Quantile q in [0, 1] with linear interpolation between order statistics (numpy.quantile's
// default "linear" method, R type 7). Throws bodyslam::Error on an empty sample or q outside [0,
// 1].
double Quantile(std::vector<double> values, double q);

double Mean(const std::vector<double>& values);
// Sample variance (ddof = 1); 0 for fewer than two values.
double SampleVariance(const std::vector<double>& values);

}  // namespace bodyslam::eval
