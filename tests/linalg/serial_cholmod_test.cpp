// SerialCholmod's scope and the inline one-thread OpenMP regions (core/common/serial_cholmod.cpp).
// Compiled with OpenMP so the regions below go through GOMP_parallel as CHOLMOD's do.
#include <doctest/doctest.h>

#include <atomic>
#include <thread>

#include <omp.h>

#include "core/common/serial_cholmod.h"

using namespace otquad;

TEST_CASE("SerialCholmod: a region it makes inactive runs inline on the caller, and teams are back after it") {
  const std::thread::id caller = std::this_thread::get_id();
  {
    const SerialCholmod serial;
    CHECK(omp_get_max_active_levels() == 0);
    std::thread::id inside;
    int threads = -1, level = -1;
#pragma omp parallel num_threads(2)
    {
      inside = std::this_thread::get_id();
      threads = omp_get_num_threads();
      level = omp_get_level();  // 0: no region was entered at all (libgomp's team of one says 1)
    }
    CHECK(inside == caller);
    CHECK(threads == 1);
    CHECK(level == 0);
  }
  CHECK(omp_get_max_active_levels() > 0);
  std::atomic<int> members{0};
  int level = -1;
#pragma omp parallel num_threads(2)
  {
    ++members;
#pragma omp master
    level = omp_get_level();
  }
  CHECK(members == 2);  // an active region still gets libgomp's team
  CHECK(level == 1);
}
