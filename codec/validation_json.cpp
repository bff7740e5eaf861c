#include "codec/validation_json.h"

// Implementation pending (being written in this session).
