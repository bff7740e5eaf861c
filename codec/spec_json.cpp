#include "codec/spec_json.h"

// Implementation pending (being written in this session).
