#include "core/linalg/lent_factor_values.h"

#include <cholmod.h>

namespace otquad::linalg {

bool lend_factor_values(cholmod_factor& factor, HugePageBuffer& buffer, double headroom) {
  if (!factor.is_super || factor.xtype != CHOLMOD_PATTERN) return false;
  const std::size_t extra = static_cast<std::size_t>(headroom * static_cast<double>(factor.xsize));
  if (!buffer.reserve(factor.xsize, factor.xsize + extra)) return false;
  factor.x = buffer.data();
  factor.xtype = CHOLMOD_REAL;
  factor.dtype = CHOLMOD_DOUBLE;
  factor.is_ll = 1;
  return true;
}

void reclaim_factor_values(cholmod_factor& factor, const HugePageBuffer& buffer) {
  if (factor.x && factor.x == buffer.data()) factor.x = nullptr;
}

}  // namespace otquad::linalg
