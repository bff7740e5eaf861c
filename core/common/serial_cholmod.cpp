#include "core/common/serial_cholmod.h"

#include <dlfcn.h>

// OpenBLAS's and OpenMP's controls, when loaded (weak: absent otherwise).
extern "C" {
void openblas_set_num_threads(int) __attribute__((weak));
int openblas_get_num_threads() __attribute__((weak));
void omp_set_max_active_levels(int) __attribute__((weak));
int omp_get_max_active_levels() __attribute__((weak));
}

// A parallel region that cannot be active (one thread asked, or no active level allowed) run
// on the calling thread, with no team. Why by hand: libgomp still builds a one-thread team for
// such a region and ends it with futex calls, and CHOLMOD's supernodal factorisation enters its
// regions several times per supernode even when SerialCholmod has made them inactive: 659k futex
// calls in the disk map of aphrodite_sub_221k, a quarter of the factorisation's samples (perf).
// Running them inline left the maps byte-identical and took the numeric factorisation 0.5 ->
// 0.17 s, the disk map 4.6 -> 3.6 s and the rectangle map 3.6-3.8 -> 2.9-3.1 s there (helper,
// LD_PRELOAD interposer, load 4.2-4.4). Defined in the executable, this wins over libgomp's
// definition for every library (the dynamic linker searches the executable first); regions that
// can be active go to libgomp's. Inline is what the OpenMP specification makes an inactive region
// anyway: a team of one thread, omp_get_thread_num() 0, barriers of one.
extern "C" void GOMP_parallel(void (*fn)(void*), void* data, unsigned num_threads, unsigned flags) {
  if (num_threads == 1 || (omp_get_max_active_levels && omp_get_max_active_levels() == 0)) {
    fn(data);
    return;
  }
  using Entry = void (*)(void (*)(void*), void*, unsigned, unsigned);
  static const Entry next = reinterpret_cast<Entry>(dlsym(RTLD_NEXT, "GOMP_parallel"));
  if (next) next(fn, data, num_threads, flags);
  else fn(data);  // no OpenMP runtime loaded: nothing could run the region in parallel
}

namespace otquad {

SerialCholmod::SerialCholmod() {
  if (openblas_set_num_threads && openblas_get_num_threads) {
    previous_blas_threads_ = openblas_get_num_threads();
    if (previous_blas_threads_ != 1) openblas_set_num_threads(1);
  }
  if (omp_set_max_active_levels && omp_get_max_active_levels) {
    previous_omp_levels_ = omp_get_max_active_levels();
    if (previous_omp_levels_ != 0) omp_set_max_active_levels(0);
  }
}

SerialCholmod::~SerialCholmod() {
  if (previous_blas_threads_ > 1) openblas_set_num_threads(previous_blas_threads_);
  if (previous_omp_levels_ > 0) omp_set_max_active_levels(previous_omp_levels_);
}

}  // namespace otquad
