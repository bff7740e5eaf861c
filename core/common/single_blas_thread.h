#pragma once
// A scope with one OpenBLAS thread, for the sparse Cholesky factorisations of the conformal and OT
// Newton steps (CHOLMOD's supernodal BLAS calls).

namespace otquad {

// One BLAS thread while it lives, the previous count restored after. The supernodes of these 2D
// Laplacians are small, so BLAS threads mostly spin and yield: on the shared 2-core machine
// (load 9) Alex's OT factorisations took 8.0 s with OpenBLAS's 2 threads and 2.4 s with one, and
// face_modelled_sub_103k's disk map 1.8-4.1 cpu s against 1.8-2.1 (load ~4); at load ~1 the
// count made no measurable difference. OpenBLAS's count is process-wide, hence the restore. A
// no-op when CHOLMOD's BLAS is not OpenBLAS.
class SingleBlasThread {
 public:
  SingleBlasThread();
  ~SingleBlasThread();
  SingleBlasThread(const SingleBlasThread&) = delete;
  SingleBlasThread& operator=(const SingleBlasThread&) = delete;

 private:
  int previous_ = 0;
};

}  // namespace otquad
