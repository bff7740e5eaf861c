#pragma once
// choose_rectangle_corners (rectangle_map.h) with the pieces map_to_rectangle shares with Newton.
#include <array>
#include <memory>
#include <string>

#include "core/conformal/laplacian_system.h"
#include "core/mesh/topology.h"
#include "core/mesh/tri_mesh.h"

namespace otquad::conformal_detail {

// `system`: make_cetm_system(mesh, topology, f) with f a boundary vertex. When the harmonic measure
// is needed, its Dirichlet problem (boundary held by a penalty, so the pattern is Newton's) is
// factorized in `system`: the symbolic analysis and the factor's memory then serve Newton, whose
// first step must not use that factor (forget_factorization). `corner_scale` > 0, mesh units.
std::array<int, 4> choose_corners(const TriMesh& mesh, const EdgeTopology& topology, LaplacianSystem& system,
                                  double corner_scale, std::string* method);

// choose_corners in two parts: the constructor makes the passes over the mesh (boundary curve, and
// for the harmonic-measure rule the centre and the Dirichlet problem's values in `system`), which
// need no factorization, so a caller can place them where a core is free; choose() then
// factorizes `system` when needed and picks the corners. `mesh`, `topology` and `system` must
// outlive the object.
class CornerChoice {
 public:
  CornerChoice(const TriMesh& mesh, const EdgeTopology& topology, LaplacianSystem& system, double corner_scale);
  ~CornerChoice();
  CornerChoice(const CornerChoice&) = delete;
  CornerChoice& operator=(const CornerChoice&) = delete;
  std::array<int, 4> choose(std::string* method);

 private:
  struct State;
  std::unique_ptr<State> state_;
};

// boundary_corner_angle_deg of four boundary vertices (one pass over the mesh instead of four).
std::array<double, 4> corner_angles_deg(const TriMesh& mesh, const std::array<int, 4>& corners, double arc);

}  // namespace otquad::conformal_detail
