#pragma once
// A CHOLMOD supernodal factor whose numeric values live in a HugePageBuffer of ours instead of a
// block CHOLMOD allocates at each first factorisation after an analysis.
#include "core/linalg/huge_page_buffer.h"

struct cholmod_factor_struct;  // cholmod_factor

namespace otquad::linalg {

// Before the first numeric factorisation of a symbolic supernodal `factor`: points its values at
// `buffer` (grown when too small, by `headroom` of the size for later, larger analyses) and marks
// it numeric LL^T, so cholmod_factorize writes into the buffer (a factorisation of a numeric
// supernodal factor overwrites its values in place). False, leaving `factor` alone, when it is
// not symbolic supernodal or the memory is not available: CHOLMOD then allocates as usual.
bool lend_factor_values(cholmod_factor_struct& factor, HugePageBuffer& buffer, double headroom = 0.1);

// Before cholmod_free_factor (or anything that frees or reallocates the values, e.g. a new
// analysis into the same factor): takes the values back when they are `buffer`'s, so CHOLMOD
// never frees memory it did not allocate.
void reclaim_factor_values(cholmod_factor_struct& factor, const HugePageBuffer& buffer);

}  // namespace otquad::linalg
