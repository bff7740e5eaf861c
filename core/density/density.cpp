#include "core/density/density.h"

// Implementation pending (being written in this session).
