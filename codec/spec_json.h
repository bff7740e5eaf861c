#pragma once
// The density spec (proto/schemas/density_spec.schema.json) from JSON into core's PipelineSpec.
#include <string>
#include <variant>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/density/density.h"
#include "core/pipeline/pipeline.h"

namespace otquad::codec {

// Errors located by JSON pointer, e.g. {"/density/bumps/0/sigma", "must be > 0"}.
using SpecErrors = std::vector<FieldError>;

// Parses and checks the spec's shape against the schema (types, unknown keys, ranges).
// Returns the spec, or the errors (a malformed document is one error at pointer "").
std::variant<PipelineSpec, SpecErrors> parse_spec(const std::string& json_text);
std::variant<PipelineSpec, SpecErrors> parse_spec(const nlohmann::json& document);

// The checks that need the mesh: vertex ids in range, vertex_scale length, rho > 0 everywhere.
SpecErrors check_spec_against_mesh(const PipelineSpec& spec, const PolygonSoup& soup);

// "pointer: message; pointer: message" for one-line CLI errors.
std::string describe(const SpecErrors& errors);

}  // namespace otquad::codec
