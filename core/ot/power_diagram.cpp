#include "core/ot/power_diagram.h"

// Implementation pending (being written in this session).
