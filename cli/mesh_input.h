#pragma once
// Reading and validating the mesh named on a command line, shared by the commands.
#include <string>

#include "core/mesh/tri_mesh.h"
#include "core/mesh/validate.h"

namespace otquad::cli {

// Reads the file; throws InputError with the rule codes when it is not a valid disk (after
// printing the report's errors to stderr). `seconds_load`/`seconds_check` receive the timings.
PolygonSoup read_valid_disk(const std::string& path, double* seconds_load = nullptr,
                            double* seconds_check = nullptr);

}  // namespace otquad::cli
