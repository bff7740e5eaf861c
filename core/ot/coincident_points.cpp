#include "core/ot/coincident_points.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <numeric>

namespace otquad {

namespace {

// Measured on a cropped camel head whose harmonic rectangle map squeezed a protrusion: sites
// 1e-14 apart (relative) made the first Newton step fail; with that pair merged the rest, down to
// 6e-9 apart, solved in 8 iterations. 1e-11 leaves three digits of margin on both sides.
constexpr double kCoincidentFraction = 1e-11;

}  // namespace

double coincidence_distance(const ConvexDomain& domain) {
  const Box2& box = domain.bounds();
  return kCoincidentFraction * std::hypot(box.width(), box.height());
}

std::optional<CoincidentPair> find_coincident_points(const std::vector<Eigen::Vector2d>& points,
                                                     double min_distance) {
  const int n = static_cast<int>(points.size());
  if (n < 2) return std::nullopt;
  Eigen::Vector2d lo = points[0];
  for (const auto& p : points) lo = lo.cwiseMin(p);
  // Cell keys relative to the lower corner keep them small enough for int64 at any offset.
  using Key = std::array<std::int64_t, 2>;
  std::vector<Key> key(n);
  for (int i = 0; i < n; ++i)
    key[i] = {static_cast<std::int64_t>(std::floor((points[i].x() - lo.x()) / min_distance)),
              static_cast<std::int64_t>(std::floor((points[i].y() - lo.y()) / min_distance))};
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int a, int b) { return key[a] < key[b] || (key[a] == key[b] && a < b); });
  std::vector<Key> sorted(n);
  for (int k = 0; k < n; ++k) sorted[k] = key[order[k]];

  std::optional<CoincidentPair> best;
  for (int i = 0; i < n; ++i) {
    // Any point closer than one cell lies in the 3 x 3 block of cells around i's.
    for (std::int64_t dx = -1; dx <= 1; ++dx) {
      const Key first = {key[i][0] + dx, key[i][1] - 1}, last = {key[i][0] + dx, key[i][1] + 1};
      auto it = std::lower_bound(sorted.begin(), sorted.end(), first);
      for (; it != sorted.end() && *it <= last; ++it) {
        const int j = order[it - sorted.begin()];
        if (j == i) continue;
        const double d = (points[i] - points[j]).norm();
        if (d >= min_distance) continue;
        const CoincidentPair pair{std::min(i, j), std::max(i, j), d};
        if (!best || pair.a < best->a || (pair.a == best->a && pair.b < best->b)) best = pair;
      }
    }
  }
  return best;
}

}  // namespace otquad
