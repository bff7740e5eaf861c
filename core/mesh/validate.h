#pragma once
// Validation of an input mesh against the topological-disk precondition. Returns a report listing
// every problem found (a bad mesh is an expected outcome, not an exception).
#include <optional>
#include <string>
#include <vector>

#include "core/mesh/tri_mesh.h"

namespace otquad {

enum class Severity { error, warning };

// One rule that the mesh breaks. Rule codes are stable (the API and tests rely on them):
// parse-error, not-triangle, nan-coordinate, degenerate-face, duplicate-face, non-manifold-edge,
// non-manifold-vertex, orientation, components, boundary-loops, euler-characteristic, and the
// warning unreferenced-vertex. (Also index-out-of-range for faces naming missing vertices.)
struct ValidationIssue {
  std::string code;
  Severity severity = Severity::error;
  std::string message;        // human text with counts, e.g. "3 boundary loops (a disk has 1)"
  long count = 0;             // how many offending elements in total
  std::vector<int> vertices;  // the first few offending vertex ids (0-based, input numbering)
  std::vector<int> faces;     // the first few offending face ids (0-based, input order)
};

struct ValidationReport {
  int num_vertices = 0, num_faces = 0;
  int referenced_vertices = 0;
  int components = 0;
  int boundary_loops = 0;
  int euler_characteristic = 0;
  std::optional<int> genus;  // when the mesh is an orientable manifold: (2 - chi - loops) / 2
  std::vector<ValidationIssue> issues;

  bool is_valid_disk() const;  // no issue of severity error
};

ValidationReport validate_mesh(const PolygonSoup& soup);

// The triangles of a soup that validated as a disk, with unreferenced vertices dropped.
// `input_vertex[i]` is the input id of vertex i of the result.
TriMesh to_tri_mesh(const PolygonSoup& soup, std::vector<int>* input_vertex = nullptr);

// The triangles of `mesh` as a soup, to validate a mesh made in code (a trimmed one, say).
PolygonSoup to_polygon_soup(const TriMesh& mesh);

}  // namespace otquad
