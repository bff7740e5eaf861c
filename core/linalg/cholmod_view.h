#pragma once
// CHOLMOD's view of our own compressed-column arrays, without a copy (CHOLMOD reads them in place).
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

}  // namespace otquad::linalg
