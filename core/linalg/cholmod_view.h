#pragma once
// CHOLMOD's views of our own arrays (compressed columns, dense columns), without a copy: CHOLMOD
// reads them in place.
#include <cstddef>
#include <vector>

#include <cholmod.h>

namespace otquad::linalg {

// The upper triangle of a symmetric n x n matrix in CSC (rows sorted within each column); the
// arrays must outlive the view's use.
inline cholmod_sparse upper_csc_view(int n, std::vector<int>& outer, std::vector<int>& inner,
                                     std::vector<double>& values) {
  cholmod_sparse a{};
  a.nrow = a.ncol = static_cast<std::size_t>(n);
  a.nzmax = inner.size();
  a.p = outer.data();
  a.i = inner.data();
  a.x = values.data();
  a.stype = 1;
  a.itype = CHOLMOD_INT;
  a.xtype = CHOLMOD_REAL;
  a.dtype = CHOLMOD_DOUBLE;
  a.sorted = 1;
  a.packed = 1;
  return a;
}

// A column of n doubles as a CHOLMOD dense n x 1 matrix (CHOLMOD reads it, never frees it).
inline cholmod_dense column_view(const double* x, std::size_t n) {
  cholmod_dense b{};
  b.nrow = b.nzmax = b.d = n;
  b.ncol = 1;
  b.x = const_cast<double*>(x);
  b.xtype = CHOLMOD_REAL;
  b.dtype = CHOLMOD_DOUBLE;
  return b;
}

}  // namespace otquad::linalg
