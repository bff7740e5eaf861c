#include "core/pipeline/pipeline.h"

// Implementation pending (being written in this session).
