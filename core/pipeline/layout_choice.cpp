#include "core/pipeline/layout_choice.h"

#include <cstdio>

#include "core/common/errors.h"
#include "core/conformal/rectangle_map.h"

namespace otquad {

const char* layout_name(Layout layout) {
  switch (layout) {
    case Layout::rectangle: return "rectangle";
    case Layout::ogrid: return "ogrid";
    case Layout::automatic: return "auto";
  }
  return "?";
}

LayoutChoice choose_layout(const TriMesh& mesh, const PipelineSpec& spec) {
  if (spec.layout == Layout::ogrid) {
    if (spec.corners)
      throw InputError("invalid-spec", "/corners: corners apply only to the rectangle layout (layout is \"ogrid\")");
    if (spec.quads.resolution)
      throw InputError("invalid-spec",
                       "/quads/resolution: an [nx, ny] grid applies only to the rectangle layout; use "
                       "quads.target_count with layout \"ogrid\"");
    return {Layout::ogrid, "the spec asks for the O-grid layout"};
  }
  if (spec.layout == Layout::rectangle) return {Layout::rectangle, "the spec asks for the rectangle layout"};
  if (spec.corners) return {Layout::rectangle, "auto: the spec names four corners"};
  if (spec.quads.resolution) return {Layout::rectangle, "auto: the spec asks for an [nx, ny] grid"};
  const ClearCorners clear = find_clear_corners(mesh);
  char text[256];
  if (clear.corners) {
    std::snprintf(text, sizeof text,
                  "auto: the boundary has four clear corners (%d clear turns carrying %.0f%% of its turning)",
                  clear.clear_turns, 100 * clear.turn_share);
    return {Layout::rectangle, text};
  }
  std::snprintf(text, sizeof text,
                "auto: the boundary has no four clear corners (%d clear turns, %.0f%% of its turning), so a "
                "rectangle's corners would sit on nearly straight boundary",
                clear.clear_turns, 100 * clear.turn_share);
  return {Layout::ogrid, text};
}

}  // namespace otquad
