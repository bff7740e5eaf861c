#include "core/common/single_blas_thread.h"

// OpenBLAS's thread-count controls, when CHOLMOD's BLAS is OpenBLAS (weak: absent otherwise).
extern "C" {
void openblas_set_num_threads(int) __attribute__((weak));
int openblas_get_num_threads() __attribute__((weak));
}

namespace otquad {

SingleBlasThread::SingleBlasThread() {
  if (openblas_set_num_threads && openblas_get_num_threads) {
    previous_ = openblas_get_num_threads();
    if (previous_ != 1) openblas_set_num_threads(1);
  }
}

SingleBlasThread::~SingleBlasThread() {
  if (previous_ > 1) openblas_set_num_threads(previous_);
}

}  // namespace otquad
