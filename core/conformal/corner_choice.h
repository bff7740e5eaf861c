#pragma once
// choose_rectangle_corners (rectangle_map.h) with the pieces map_to_rectangle shares with Newton.
#include <array>
#include <string>

#include "core/conformal/laplacian_system.h"
#include "core/mesh/topology.h"
#include "core/mesh/tri_mesh.h"

namespace otquad::conformal_detail {

// `system`: make_cetm_system(mesh, topology, f) with f a boundary vertex, analysed with the boundary
// last (analyse_pattern_with_last) and holding Newton's first Hessian factorized
// (make_factorized_initial_system): when the harmonic measure is needed, its Dirichlet problem is solved
// with that factor's leading block (or, failing that, with a factorization of its own).
// `corner_scale` > 0, mesh units.
std::array<int, 4> choose_corners(const TriMesh& mesh, const EdgeTopology& topology, const LaplacianSystem& system,
                                  double corner_scale, std::string* method);

// boundary_corner_angle_deg of four boundary vertices (one pass over the mesh instead of four).
std::array<double, 4> corner_angles_deg(const TriMesh& mesh, const std::array<int, 4>& corners, double arc);

}  // namespace otquad::conformal_detail
