#include "core/common/serial_cholmod.h"

// OpenBLAS's and OpenMP's controls, when loaded (weak: absent otherwise).
extern "C" {
void openblas_set_num_threads(int) __attribute__((weak));
int openblas_get_num_threads() __attribute__((weak));
void omp_set_max_active_levels(int) __attribute__((weak));
int omp_get_max_active_levels() __attribute__((weak));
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
