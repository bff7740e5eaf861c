#include <doctest/doctest.h>

#include <cmath>

#include "core/common/stats.h"

TEST_CASE("summarize: mean, std and percentiles of a known sample") {
  std::vector<double> v;
  for (int i = 0; i <= 100; ++i) v.push_back(i);
  const auto s = otquad::summarize(v);
  CHECK(s.count == 101);
  CHECK(s.mean == doctest::Approx(50));
  CHECK(s.min == 0);
  CHECK(s.max == 100);
  CHECK(s.p50 == 50);
  CHECK(s.p05 == 5);
  CHECK(s.p99 == 99);
  CHECK(s.std == doctest::Approx(std::sqrt(850.0)));
}

TEST_CASE("summarize: empty sample gives zeros") {
  const auto s = otquad::summarize({});
  CHECK(s.count == 0);
  CHECK(s.mean == 0);
}
