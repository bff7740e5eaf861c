#include "core/mesh/validate.h"

// Implementation pending (being written in this session).
