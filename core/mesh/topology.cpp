#include "core/mesh/topology.h"

// Implementation pending (being written in this session).
