#pragma once
#include <string>

#include <nlohmann/json.hpp>

namespace otquad::cli {

// Writes pretty JSON atomically (temp file + rename); throws InputError("io-error") on failure.
void write_json_file(const std::string& path, const nlohmann::json& document);
// Whole file as text; throws InputError("io-error") naming the path.
std::string read_text_file(const std::string& path);

}  // namespace otquad::cli
