#pragma once
#include <string>

#include "core/mesh/tri_mesh.h"
#include "core/pipeline/pipeline.h"

namespace otquad::cli {

// Reads SPEC.json and checks it, also against the mesh; throws InputError("invalid-spec") with
// every error's JSON pointer and rule on one line.
PipelineSpec read_spec(const std::string& path, const PolygonSoup& soup);

}  // namespace otquad::cli
