#pragma once
// A scope in which CHOLMOD runs on the calling thread only: one OpenBLAS thread for its supernodal
// BLAS calls and no OpenMP team for its own parallel loops. Used by the conformal disk map and
// the OT Newton steps.

namespace otquad {

// While it lives: one OpenBLAS thread and OpenMP parallel regions run serially (max active levels
// 0); the previous settings are restored after. Why:
// - The supernodes of these 2D Laplacians are small, so BLAS threads mostly spin and yield: on the
//   shared 2-core machine (load 9) Alex's OT factorisations took 8.0 s with OpenBLAS's 2 threads
//   and 2.4 s with one.
// - Debian's CHOLMOD is built with a fixed team of 4 OpenMP threads (CHOLMOD_OMP_NUM_THREADS)
//   for zeroing and scattering into supernodes. On 2 cores that team cost more than it saved:
//   face_modelled_sub_103k's four factorisations took 1.87 s with it and 1.37 s without (load 1).
// OpenBLAS's count is process-wide, OpenMP's level limit belongs to the calling thread (libgomp):
// a guard serves CHOLMOD calls on the thread that made it, so a task that factorises on another
// thread makes its own. Both are restored after. No-ops when CHOLMOD's BLAS is not OpenBLAS or
// no OpenMP runtime is loaded (weak symbols).
class SerialCholmod {
 public:
  SerialCholmod();
  ~SerialCholmod();
  SerialCholmod(const SerialCholmod&) = delete;
  SerialCholmod& operator=(const SerialCholmod&) = delete;

 private:
  int previous_blas_threads_ = 0;
  int previous_omp_levels_ = -1;
};

}  // namespace otquad
