#include "core/mesh/mesh_io.h"

// Implementation pending (being written in this session).
