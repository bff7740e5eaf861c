#include "core/conformal/rectangle_map.h"

// Implementation pending (being written in this session).
