#include "core/mesh/parameterization_check.h"

#include <cmath>
#include <string>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>

#include "core/common/errors.h"

namespace otquad {

namespace {
using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;

bool finite(const Eigen::Vector2d& p) { return std::isfinite(p.x()) && std::isfinite(p.y()); }
}  // namespace

int orient2d_exact(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c) {
  // CGAL's filtered predicate is only defined for finite doubles; a NaN/inf image counts as
  // degenerate so callers flag it instead of reading an arbitrary sign.
  if (!finite(a) || !finite(b) || !finite(c)) return 0;
  const auto o = CGAL::orientation(Kernel::Point_2(a.x(), a.y()), Kernel::Point_2(b.x(), b.y()),
                                   Kernel::Point_2(c.x(), c.y()));
  return o == CGAL::LEFT_TURN ? 1 : (o == CGAL::RIGHT_TURN ? -1 : 0);
}

std::vector<int> non_positive_faces(const std::vector<std::array<int, 3>>& faces,
                                    const std::vector<Eigen::Vector2d>& uv) {
  std::vector<int> out;
  const int n = static_cast<int>(uv.size());
  for (int f = 0; f < static_cast<int>(faces.size()); ++f) {
    const auto& t = faces[f];
    for (int v : t)
      if (v < 0 || v >= n)
        throw InputError("index-out-of-range", "face " + std::to_string(f) + " names vertex " +
                                                   std::to_string(v) + " but there are " +
                                                   std::to_string(n) + " uv points");
    if (orient2d_exact(uv[t[0]], uv[t[1]], uv[t[2]]) <= 0) out.push_back(f);
  }
  return out;
}

}  // namespace otquad
