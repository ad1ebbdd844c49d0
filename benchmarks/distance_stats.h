#pragma once
// Summary statistics of distances for the benchmark tools (augment_report, fit_robustness).
#include <algorithm>
#include <cmath>
#include <vector>

namespace skinbank::bench {

struct DistanceStats {
  double rms = 0, p95 = 0, p99 = 0, max = 0;
};

//! RMS, 95th and 99th percentile (nearest rank below) and maximum of d; all 0 when d is empty.
inline DistanceStats distance_stats(std::vector<double> d) {
  DistanceStats s;
  if (d.empty()) return s;
  double sum = 0;
  for (double x : d) sum += x * x;
  s.rms = std::sqrt(sum / double(d.size()));
  std::sort(d.begin(), d.end());
  s.p95 = d[std::min(d.size() - 1, std::size_t(0.95 * double(d.size())))];
  s.p99 = d[std::min(d.size() - 1, std::size_t(0.99 * double(d.size())))];
  s.max = d.back();
  return s;
}

}  // namespace skinbank::bench
