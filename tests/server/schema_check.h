#pragma once
// Validation of JSON documents against proto/schemas (valijson, draft-07).
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace otquad::testing {

std::string proto_dir();  // the repository's proto/ folder

// Problems found validating `document` against proto/schemas/<schema>.schema.json; empty = valid.
std::vector<std::string> schema_errors(const std::string& schema, const nlohmann::json& document);

}  // namespace otquad::testing
