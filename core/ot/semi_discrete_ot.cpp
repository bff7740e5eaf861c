#include "core/ot/semi_discrete_ot.h"

// Implementation pending (being written in this session).
