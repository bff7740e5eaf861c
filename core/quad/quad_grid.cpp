#include "core/quad/quad_mesh.h"

// Implementation pending (being written in this session).
