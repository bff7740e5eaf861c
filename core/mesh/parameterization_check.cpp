#include "core/mesh/parameterization_check.h"

// Implementation pending (being written in this session).
