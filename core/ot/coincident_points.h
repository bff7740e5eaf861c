#pragma once
// Sites too close for the power diagram. Its constructions (vertices, areas) are in double
// precision, so two sites a few ulps apart cannot be given separate cells of a prescribed area:
// such a problem fails in the first Newton step with no admissible step, which says nothing
// about the cause. These find the pair up front so the caller can say where it is.
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "core/common/convex_domain.h"

namespace otquad {

struct CoincidentPair {
  int a = -1, b = -1;  // a < b
  double distance = 0;
};

// The distance below which two sites in `domain` count as coincident: kCoincidentFraction of
// the domain's bounding-box diagonal.
double coincidence_distance(const ConvexDomain& domain);

// A pair of `points` closer than `min_distance` (> 0), if any; the one with the smallest first
// index. O(n log n): points are sorted by their cell in a grid of cell size min_distance.
std::optional<CoincidentPair> find_coincident_points(const std::vector<Eigen::Vector2d>& points,
                                                     double min_distance);

}  // namespace otquad
