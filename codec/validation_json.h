#pragma once
// The mesh validation report as JSON (used by `otquad check --json` and the API's 422 answers).
#include <nlohmann/json.hpp>

#include "core/mesh/validate.h"

namespace otquad::codec {

nlohmann::json to_json(const ValidationReport& report);

}  // namespace otquad::codec
