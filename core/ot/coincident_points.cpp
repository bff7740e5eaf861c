#include "core/ot/coincident_points.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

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
  // Cell keys relative to the lower corner keep them small enough for int64 at any offset. The
  // keys are sorted with their points inline (not an index sort) for locality: at 222k points
  // this check runs on every pipeline call and the indirect version took 0.4 s.
  struct Cell {
    std::int64_t x, y;
    int point;
    bool operator<(const Cell& o) const { return x != o.x ? x < o.x : (y != o.y ? y < o.y : point < o.point); }
  };
  std::vector<Cell> cells(n);
  for (int i = 0; i < n; ++i)
    cells[i] = {static_cast<std::int64_t>(std::floor((points[i].x() - lo.x()) / min_distance)),
                static_cast<std::int64_t>(std::floor((points[i].y() - lo.y()) / min_distance)), i};
  std::sort(cells.begin(), cells.end());

  std::optional<CoincidentPair> best;
  auto consider = [&](int i, int j) {
    const double d = (points[i] - points[j]).norm();
    if (d >= min_distance) return;
    const CoincidentPair pair{std::min(i, j), std::max(i, j), d};
    if (!best || pair.a < best->a || (pair.a == best->a && pair.b < best->b)) best = pair;
  };
  // Any point closer than one cell lies in the 3 x 3 block of cells around a point's own. Each
  // pair is met once, from its lexicographically smaller cell: the rest of its own column up to
  // one row above, and the next column's three rows. The next column's start only moves forward
  // as the sweep does, so the whole sweep is linear after the sort.
  auto before = [](const Cell& c, std::int64_t x, std::int64_t y) { return c.x < x || (c.x == x && c.y < y); };
  int next_column = 0;
  for (int s = 0; s < n; ++s) {
    const Cell& c = cells[s];
    for (int t = s + 1; t < n && cells[t].x == c.x && cells[t].y <= c.y + 1; ++t) consider(c.point, cells[t].point);
    while (next_column < n && before(cells[next_column], c.x + 1, c.y - 1)) ++next_column;
    for (int t = next_column; t < n && cells[t].x == c.x + 1 && cells[t].y <= c.y + 1; ++t)
      consider(c.point, cells[t].point);
  }
  return best;
}

}  // namespace otquad
