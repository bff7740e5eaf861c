#pragma once
// Summary statistics of a sample, as reported for distortion and quality measures.
#include <vector>

namespace otquad {

struct Summary {
  long count = 0;
  double mean = 0, std = 0, min = 0, max = 0;
  double p01 = 0, p05 = 0, p50 = 0, p95 = 0, p99 = 0;
};

// Percentiles by nearest rank on a sorted copy. An empty sample gives all zeros.
Summary summarize(std::vector<double> values);

}  // namespace otquad
