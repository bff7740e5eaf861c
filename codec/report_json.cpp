#include "codec/report_json.h"

// Implementation pending (being written in this session).
