#pragma once
// Which parameter domain a job uses: the rectangle (four boundary corners become the grid's
// corners) or the disk with an O-grid (no boundary corner at all).
#include <string>

#include "core/mesh/tri_mesh.h"
#include "core/pipeline/pipeline.h"

namespace otquad {

struct LayoutChoice {
  Layout layout = Layout::rectangle;  // never Layout::automatic
  std::string reason;                 // one sentence for the report
};

// The spec's layout, or for Layout::automatic: the rectangle when the spec pins the rectangle
// (corners or an [nx, ny] resolution) or the boundary has four clear corners (find_clear_corners),
// else the O-grid, since a grid corner on a smooth boundary inherits its nearly flat angle.
// Throws InputError("invalid-spec") for corners or a resolution with layout "ogrid".
LayoutChoice choose_layout(const TriMesh& mesh, const PipelineSpec& spec);

const char* layout_name(Layout layout);

}  // namespace otquad
