#pragma once
// The density spec (proto/schemas/density_spec.schema.json) from JSON into core's PipelineSpec.
#include <string>
#include <optional>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/density/density.h"
#include "core/pipeline/pipeline.h"

namespace otquad::codec {

// Errors located by JSON pointer, e.g. {"/density/bumps/0/sigma", "must be > 0"}.
using SpecErrors = std::vector<FieldError>;

struct SpecParse {
  std::optional<PipelineSpec> spec;  // set when there are no errors
  bool malformed_json = false;       // the text is not JSON at all (HTTP 400 rather than 422)
  SpecErrors errors;                 // schema and value errors, each at its JSON pointer
};

// Parses the spec and checks it against proto/schemas/density_spec.schema.json (types, unknown
// keys, ranges) and the finite-value rules that need no mesh.
SpecParse parse_spec(const std::string& json_text);
SpecParse parse_spec(const nlohmann::json& document);

// The checks that need the mesh: vertex ids in range, vertex_scale length, rho > 0 everywhere.
SpecErrors check_spec_against_mesh(const PipelineSpec& spec, const PolygonSoup& soup);

// "pointer: message; pointer: message" for one-line CLI errors.
std::string describe(const SpecErrors& errors);

}  // namespace otquad::codec
