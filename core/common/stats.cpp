#include "core/common/stats.h"

#include <algorithm>
#include <cmath>

namespace otquad {

Summary summarize(std::vector<double> values) {
  Summary s;
  s.count = static_cast<long>(values.size());
  if (values.empty()) return s;
  std::sort(values.begin(), values.end());
  double sum = 0;
  for (double v : values) sum += v;
  s.mean = sum / values.size();
  double sq = 0;
  for (double v : values) sq += (v - s.mean) * (v - s.mean);
  s.std = std::sqrt(sq / values.size());
  s.min = values.front();
  s.max = values.back();
  auto pct = [&](double p) {
    const auto idx = static_cast<size_t>(std::llround(p * (values.size() - 1)));
    return values[std::min(idx, values.size() - 1)];
  };
  s.p01 = pct(0.01);
  s.p05 = pct(0.05);
  s.p50 = pct(0.50);
  s.p95 = pct(0.95);
  s.p99 = pct(0.99);
  return s;
}

}  // namespace otquad
