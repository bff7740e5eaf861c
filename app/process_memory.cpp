#include "app/process_memory.h"

#include <malloc.h>
#include <unistd.h>

#include <cstdlib>

namespace otquad::app {

void configure_process_memory(char** argv) {
  // The sparse Cholesky factorisations of the conformal and OT Newton steps allocate and free
  // blocks of tens of MB each iteration; above glibc's mmap threshold each comes fresh from the
  // kernel and is zero-filled page by page (a fifth of the OT time at 100k points, perf). Keep
  // them in the heap for reuse instead.
  mallopt(M_MMAP_THRESHOLD, 1 << 30);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  // glibc reads its tunables only at start-up, hence the re-exec. With huge pages the fresh
  // factors (118 MB at 222k vertices) fault in 2 MB instead of 4 kB at a time: aphrodite_sub_221k's
  // whole run 6.97-7.32 -> 6.54-6.82 s, peak 417 -> 421 MiB (BENCHMARKS.md, session 5).
  if (std::getenv("GLIBC_TUNABLES") != nullptr || std::getenv("OTQUAD_NO_HUGEPAGES") != nullptr) return;
  if (setenv("GLIBC_TUNABLES", "glibc.malloc.hugetlb=1", 0) != 0) return;
  execv("/proc/self/exe", argv);
  unsetenv("GLIBC_TUNABLES");
}

}  // namespace otquad::app
