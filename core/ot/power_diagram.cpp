#include "core/ot/power_diagram.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <numbers>
#include <utility>

#include <CGAL/Delaunay_triangulation_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/hilbert_sort.h>
#include <CGAL/Regular_triangulation_2.h>
#include <CGAL/Regular_triangulation_face_base_2.h>
#include <CGAL/Regular_triangulation_vertex_base_2.h>
#include <CGAL/Spatial_sort_traits_adapter_2.h>
#include <CGAL/Triangulation_data_structure_2.h>
#include <CGAL/Triangulation_face_base_with_info_2.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>
#include <CGAL/property_map.h>
#include <CGAL/spatial_sort.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/partitioner.h>

#include "core/common/timer.h"
#include "core/ot/power_diagram_engine.h"

namespace otquad {
namespace detail {
namespace {

// Epick: filtered exact predicates (power tests, orientations) with double constructions; we
// never construct anything with CGAL, only read the combinatorics.
using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using VertexBase = CGAL::Triangulation_vertex_base_with_info_2<int, Kernel,
                                                               CGAL::Regular_triangulation_vertex_base_2<Kernel>>;
// A face's info is its index in PowerDiagramEngine::Impl::faces (see FaceRecord).
using FaceBase = CGAL::Triangulation_face_base_with_info_2<int, Kernel, CGAL::Regular_triangulation_face_base_2<Kernel>>;
using Tds = CGAL::Triangulation_data_structure_2<VertexBase, FaceBase>;

// Epick with a floating-point (semi-static) filter in front of the 4-point power test. CGAL 5.5
// has static filters for orientation and in-circle but not for this predicate, so every call
// went through interval arithmetic (rounding-mode switches): 18% of all instructions of a solve
// (callgrind, 21k points). The determinant is evaluated in doubles after translating t to the
// origin, as CGAL does; its rounding error is below 2e-15 times the permanent (the same sum with
// absolute values, |z| replaced by |dx|^2 + |dy|^2 + |w_p| + |w_t|), so a value beyond 1e-14
// times the permanent has a certain sign. Anything closer (degenerate and near-degenerate
// configurations: co-circular points, collinear sides) and tiny magnitudes (underflow) go to
// CGAL's exact predicate.
//
// The filter's verdict: +1 (ON_POSITIVE_SIDE) or -1 when the double evaluation certifies the sign
// of the power test of t against the oriented power circle of (p, q, r), else 0 (ask CGAL).
inline int filtered_power_side(double px, double py, double pw, double qx, double qy, double qw, double rx, double ry,
                               double rw, double tx, double ty, double tw) {
  const double dpx = px - tx, dpy = py - ty;
  const double dqx = qx - tx, dqy = qy - ty;
  const double drx = rx - tx, dry = ry - ty;
  const double sp = dpx * dpx + dpy * dpy, sq = dqx * dqx + dqy * dqy, sr = drx * drx + dry * dry;
  const double dpz = sp - pw + tw, dqz = sq - qw + tw, drz = sr - rw + tw;
  const double det = dpx * (dqy * drz - dqz * dry) - dqx * (dpy * drz - dpz * dry) + drx * (dpy * dqz - dpz * dqy);
  const double atw = std::abs(tw);
  const double zp = sp + std::abs(pw) + atw, zq = sq + std::abs(qw) + atw, zr = sr + std::abs(rw) + atw;
  const double permanent = std::abs(dpx) * (std::abs(dqy) * zr + zq * std::abs(dry)) +
                           std::abs(dqx) * (std::abs(dpy) * zr + zp * std::abs(dry)) +
                           std::abs(drx) * (std::abs(dpy) * zq + zp * std::abs(dqy));
  const double bound = 1e-14 * permanent;
  if (permanent > 1e-200 && permanent < 1e200) {
    if (det > bound) return 1;
    if (det < -bound) return -1;
  }
  return 0;
}

struct FilteredTraits : Kernel {
  struct Power_side_of_oriented_power_circle_2 {
    using result_type = CGAL::Oriented_side;
    using Weighted_point = Kernel::Weighted_point_2;
    CGAL::Oriented_side operator()(const Weighted_point& p, const Weighted_point& q, const Weighted_point& r,
                                   const Weighted_point& t) const {
      const int side = filtered_power_side(p.x(), p.y(), p.weight(), q.x(), q.y(), q.weight(), r.x(), r.y(),
                                           r.weight(), t.x(), t.y(), t.weight());
      if (side > 0) return CGAL::ON_POSITIVE_SIDE;
      if (side < 0) return CGAL::ON_NEGATIVE_SIDE;
      return Kernel().power_side_of_oriented_power_circle_2_object()(p, q, r, t);
    }
    CGAL::Oriented_side operator()(const Weighted_point& p, const Weighted_point& q, const Weighted_point& t) const {
      return Kernel().power_side_of_oriented_power_circle_2_object()(p, q, t);
    }
    CGAL::Oriented_side operator()(const Weighted_point& p, const Weighted_point& t) const {
      return Kernel().power_side_of_oriented_power_circle_2_object()(p, t);
    }
  };
  Power_side_of_oriented_power_circle_2 power_side_of_oriented_power_circle_2_object() const { return {}; }
};
using RegularTriangulation = CGAL::Regular_triangulation_2<FilteredTraits, Tds>;
using WeightedPoint = RegularTriangulation::Weighted_point;

// One 2-2 flip: the ends of the new edge (`first`, `second`) and the point indices of the old one.
struct Flip {
  RegularTriangulation::Vertex_handle first, second;
  int old_a, old_b;
};

// A face of a triangulation as plain indices, so that the pass over all edges in
// mark_failing_edges reads small arrays instead of chasing face and vertex pointers (at 103k
// points that pass was nearly all of a flip update near the solution: 21 ms of 22). Kept in step
// with the faces through flips by refresh_records.
struct FaceRecord {
  int vertex[3];    // point indices; -1 for the infinite vertex
  int opposite[3];  // the point of the neighbour across edge i; -1 for the infinite vertex
};

// A convex polygon in coordinates local to its site; edge k runs from vertex k to k+1 and
// carries `tag[k]`: -1 for a domain side, else the adjacency slot of the neighbour whose
// bisector it lies on.
struct Polygon {
  std::vector<Eigen::Vector2d> vertex;
  std::vector<int> tag;
  std::vector<double> side;  // scratch of clip_polygon when this is its output
  void clear() {
    vertex.clear();
    tag.clear();
  }
  void push(const Eigen::Vector2d& v, int t) {
    vertex.push_back(v);
    tag.push_back(t);
  }
};

// Sutherland-Hodgman against {z : a.z <= b}; the new edge along the line gets `label`. Returns
// false, leaving `out` untouched, when the whole polygon is inside (nothing to clip: the caller
// keeps `in`). No modulo in the vertex loop: an integer division per vertex was a fifth of the
// clipping's cost.
bool clip_polygon(const Polygon& in, const Eigen::Vector2d& a, double b, int label, Polygon& out) {
  const std::size_t m = in.vertex.size();
  if (m == 0) return false;
  out.side.resize(m);
  bool all_inside = true;
  for (std::size_t k = 0; k < m; ++k) {
    out.side[k] = a.dot(in.vertex[k]) - b;
    all_inside = all_inside && out.side[k] <= 0;
  }
  if (all_inside) return false;
  out.clear();
  std::size_t prev = m - 1;
  for (std::size_t k = 0; k < m; prev = k++) {
    const Eigen::Vector2d& p = in.vertex[prev];
    const Eigen::Vector2d& q = in.vertex[k];
    const double s_prev = out.side[prev], s_q = out.side[k];
    const bool p_in = s_prev <= 0, q_in = s_q <= 0;
    if (p_in && q_in) {
      out.push(p, in.tag[prev]);
    } else if (p_in && !q_in) {
      const double t = s_prev / (s_prev - s_q);
      out.push(p, in.tag[prev]);
      out.push(p + t * (q - p), label);
    } else if (!p_in && q_in) {
      const double t = s_prev / (s_prev - s_q);
      out.push(p + t * (q - p), in.tag[prev]);
    }
  }
  return true;
}

// True when the convex, counter-clockwise `poly` holds `c` (closed).
bool surrounds(const Polygon& poly, const Eigen::Vector2d& c) {
  const std::size_t m = poly.vertex.size();
  for (std::size_t k = 0; k < m; ++k) {
    const Eigen::Vector2d& p = poly.vertex[k];
    const Eigen::Vector2d e = poly.vertex[(k + 1) % m] - p, u = c - p;
    if (e.x() * u.y() - e.y() * u.x() < 0) return false;
  }
  return true;
}

// Clips the cell `*cur` (coordinates local to its site y, already inside the polygon's bounding
// box) to the polygon domain; the result ends up in `*cur`. Clipping every cell by all N edges
// would cost N per cell for a 1024-gon disk, so: a cell inside the polygon's inner disk is left
// alone (most of them), and any other one only meets the edges in its angular range about the
// inner disk's centre c: a point x of the cell outside the polygon leaves it, on the segment
// from c, through the edge at x's own angle, so it is cut off by that edge's half-plane. A cell
// that holds c (or nearly: its angular range is then close to pi and the atan2 rounding could
// misplace a vertex across the cut) gets every edge.
void clip_to_polygon(const ConvexDomain& domain, const Eigen::Vector2d& y, Polygon*& cur, Polygon*& next) {
  if (cur->vertex.empty()) return;
  const Eigen::Vector2d c = domain.interior_point() - y;
  const double r2 = domain.inner_radius() * domain.inner_radius();
  if (std::all_of(cur->vertex.begin(), cur->vertex.end(), [&](const Eigen::Vector2d& p) { return (p - c).squaredNorm() <= r2; }))
    return;
  const std::vector<Eigen::Vector2d>& corner = domain.polygon_vertices();
  const int n = static_cast<int>(corner.size());
  ConvexDomain::EdgeRange range{0, n};
  if (!surrounds(*cur, c)) {
    // Angles relative to the farthest vertex: a vertex at c (rounding-close) has no direction.
    const Eigen::Vector2d u0 = *std::max_element(cur->vertex.begin(), cur->vertex.end(), [&](const auto& p, const auto& q) {
      return (p - c).squaredNorm() < (q - c).squaredNorm();
    }) - c;
    double lo = 0, hi = 0;
    for (const Eigen::Vector2d& p : cur->vertex) {
      const Eigen::Vector2d u = p - c;
      const double angle = std::atan2(u0.x() * u.y() - u0.y() * u.x(), u0.dot(u));
      lo = std::min(lo, angle);
      hi = std::max(hi, angle);
    }
    // The margin only adds edges, which is always safe (the polygon is inside each half-plane).
    constexpr double kMargin = 1e-9, kNearlyHalfTurn = std::numbers::pi - 1e-6;
    if (hi - lo < kNearlyHalfTurn) range = domain.edges_in_angles(std::atan2(u0.y(), u0.x()) + lo - kMargin, hi - lo + 2 * kMargin);
  }
  for (int k = 0; k < range.count && !cur->vertex.empty(); ++k) {
    const int e = (range.first + k) % n;
    const Eigen::Vector2d& a = corner[e];
    const Eigen::Vector2d edge = corner[(e + 1) % n] - a;
    const Eigen::Vector2d outward(edge.y(), -edge.x());
    if (clip_polygon(*cur, outward, outward.dot(a - y), -1, *next)) std::swap(cur, next);
  }
}

// Clips the cell `*cur` (local to its site y) to the box; the result ends up in `*cur`.
void clip_to_box(const Box2& box, const Eigen::Vector2d& y, Polygon*& cur, Polygon*& next) {
  const Eigen::Vector2d lo = box.lo - y, hi = box.hi - y;
  if (std::all_of(cur->vertex.begin(), cur->vertex.end(), [&](const Eigen::Vector2d& p) {
        return p.x() >= lo.x() && p.y() >= lo.y() && p.x() <= hi.x() && p.y() <= hi.y();
      }))
    return;
  const Eigen::Vector2d normal[4] = {{1, 0}, {0, 1}, {-1, 0}, {0, -1}};
  const double offset[4] = {hi.x(), hi.y(), -lo.x(), -lo.y()};
  for (int side = 0; side < 4 && !cur->vertex.empty(); ++side)
    if (clip_polygon(*cur, normal[side], offset[side], -1, *next)) std::swap(cur, next);
}

}  // namespace

struct PowerDiagramEngine::Impl {
  std::vector<Eigen::Vector2d> points;
  ConvexDomain domain;
  std::vector<Kernel::Point_2> cgal_points;
  std::vector<std::size_t> order;  // Hilbert (spatial sort) insertion order, computed once
  std::vector<char> present;
  std::vector<int> degree;
  std::vector<std::pair<int, int>> edges;
  std::vector<double> facet_lengths;  // per adjacency slot, as seen from the slot's row cell
  // Two triangulations: `tri[current]` is the last one that hid no point (for `current_weights`),
  // the start of the next flips; rebuilds go into the other one, which becomes current when it
  // hides no point. So a rejected line-search trial that hid a point (flips fail, undone,
  // rebuild) does not force the next trial to rebuild too. On face103k (load ~4.5) one of the
  // two retrials after a hidden point now flips in 0.03 s instead of rebuilding in 0.08 s (the
  // other's flips still get stuck); rebuilds 5 -> 4 of 13 evaluations. `handles[t][i]` is point
  // i's vertex in tri[t].
  RegularTriangulation tri[2];
  std::vector<RegularTriangulation::Vertex_handle> handles[2];
  // All faces of tri[t] (infinite ones too), for parallel passes over them. Flips and their undo
  // rewrite two faces in place, so the list stays valid until the next rebuild of tri[t].
  std::vector<RegularTriangulation::Face_handle> faces[2];
  std::vector<FaceRecord> records[2];  // of faces[t], index for index
  std::vector<RegularTriangulation::Face_handle> touched;  // faces flipped since records were refreshed
  std::vector<std::uint8_t> failing;  // per face of tri[current], see mark_failing_edges
  int current = 0;
  // How the last triangulate() got its answer: by flips from tri[current] (`flipped` holds them),
  // and whether the answer is now tri[current].
  bool from_flips = false, committed = false;
  // The sorted neighbour rows of tri[current] (CSR), the start of patch_neighbour_rows.
  std::vector<int> row_offsets, row_neighbours;
  std::vector<std::pair<std::pair<int, int>, int>> row_changes;
  bool reusable = false;  // tri[current] is valid
  std::vector<double> current_weights;
  std::vector<RegularTriangulation::Edge> stack;
  std::vector<Flip> flipped;
  int rebuilds = 0, flip_updates = 0;

  // nullptr when `reject_hidden` and the flips proved a point hidden (tri[current] unchanged).
  const RegularTriangulation* triangulate(const std::vector<double>& weights, bool reject_hidden);
};

namespace {

// Points get their new weights in place.
void set_weights(const std::vector<RegularTriangulation::Vertex_handle>& handles,
                 const std::vector<Kernel::Point_2>& points, const std::vector<double>& weights) {
  for (std::size_t i = 0; i < handles.size(); ++i) handles[i]->set_point(WeightedPoint(points[i], weights[i]));
}

FaceRecord face_record(const RegularTriangulation& rt, RegularTriangulation::Face_handle f) {
  FaceRecord r{};
  for (int i = 0; i < 3; ++i) {
    const RegularTriangulation::Vertex_handle v = f->vertex(i);
    r.vertex[i] = rt.is_infinite(v) ? -1 : v->info();
    const RegularTriangulation::Face_handle g = f->neighbor(i);
    const RegularTriangulation::Vertex_handle o = g->vertex(g->index(f));
    r.opposite[i] = rt.is_infinite(o) ? -1 : o->info();
  }
  return r;
}

// After a rebuild: numbers the faces (their info) in the order of `faces` and records them all.
void record_all_faces(const RegularTriangulation& rt, const std::vector<RegularTriangulation::Face_handle>& faces,
                      std::vector<FaceRecord>& records) {
  for (std::size_t k = 0; k < faces.size(); ++k) faces[k]->info() = static_cast<int>(k);
  records.resize(faces.size());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, faces.size(), 8192), [&](const tbb::blocked_range<std::size_t>& range) {
    for (std::size_t k = range.begin(); k != range.end(); ++k) records[k] = face_record(rt, faces[k]);
  });
}

// After flips (or their undo): re-records the flipped faces, and in each of their neighbours the
// vertex across the shared edge (the neighbours' own vertices are unchanged unless they were
// flipped too, and then they are re-recorded themselves); clears `touched`.
void refresh_records(const RegularTriangulation& rt, std::vector<RegularTriangulation::Face_handle>& touched,
                     std::vector<FaceRecord>& records) {
  for (const RegularTriangulation::Face_handle f : touched) {
    const FaceRecord& r = records[f->info()] = face_record(rt, f);
    for (int i = 0; i < 3; ++i) {
      const RegularTriangulation::Face_handle g = f->neighbor(i);
      records[g->info()].opposite[g->index(f)] = r.vertex[i];
    }
  }
  touched.clear();
}

// The interior edges whose opposite vertex conflicts with the face (the flip candidates of
// update_by_flips), as bit i of failing[k] for the edge (faces[k], i); each edge is tested once,
// from the face whose own vertex opposite the edge has the lower index. A read-only pass over the
// faces, so it runs in parallel:
// testing all ~310k edges serially cost 20-30 ms per evaluation at 103k points whatever the
// number of flips, which near the solution is a few hundred. Measured per pass (load 2.6-2.7,
// 3 runs each): face103k 14.6-23.8 ms parallel, 22.4-30.8 serial; a random 20k bump problem
// 2.6-3.4 ms against 3.4-4.4. Fixed chunks of 8192 faces: on the shared machine the second
// thread often starts late, and then holds at most one chunk the first one has to wait for.
// The test reads the face records and the points' coordinates and weights from their arrays and
// evaluates the power test's floating-point filter itself (the very arithmetic of FilteredTraits,
// so the verdicts are the same); only what the filter leaves open goes to CGAL through the faces.
// Walking the faces' and vertices' pointers instead cost 20-22 ms per pass on face103k, the
// records 6-19 ms (mostly 11-13), with the same instruction count (callgrind): the walk waited
// on memory (load 4-5.6 on the 2 cores). record_all_faces costs 13-38 ms per rebuild.
void mark_failing_edges(const RegularTriangulation& rt, const std::vector<RegularTriangulation::Face_handle>& faces,
                        const std::vector<FaceRecord>& records, const std::vector<Eigen::Vector2d>& points,
                        const std::vector<double>& weights, std::vector<std::uint8_t>& failing) {
  failing.assign(faces.size(), 0);
  const auto mark = [&](const tbb::blocked_range<std::size_t>& range) {
    for (std::size_t k = range.begin(); k != range.end(); ++k) {
      const FaceRecord& f = records[k];
      if (f.vertex[0] < 0 || f.vertex[1] < 0 || f.vertex[2] < 0) continue;
      const Eigen::Vector2d &p = points[f.vertex[0]], &q = points[f.vertex[1]], &r = points[f.vertex[2]];
      const double pw = weights[f.vertex[0]], qw = weights[f.vertex[1]], rw = weights[f.vertex[2]];
      std::uint8_t bits = 0;
      for (int i = 0; i < 3; ++i) {
        const int t = f.opposite[i];
        if (t < 0 || t < f.vertex[i]) continue;
        int side = filtered_power_side(p.x(), p.y(), pw, q.x(), q.y(), qw, r.x(), r.y(), rw, points[t].x(),
                                       points[t].y(), weights[t]);
        if (side == 0) {
          const RegularTriangulation::Face_handle fh = faces[k], gh = fh->neighbor(i);
          side = rt.power_test(fh, gh->vertex(gh->index(fh))->point(), true) == CGAL::ON_POSITIVE_SIDE ? 1 : -1;
        }
        if (side > 0) bits |= 1u << i;
      }
      failing[k] = bits;
    }
  };
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, faces.size(), 8192), mark, tbb::simple_partitioner());
}

// How update_by_flips ended.
enum class FlipOutcome {
  regular,      // `rt` is the regular triangulation of the new weights
  stuck,        // a flip it needs is not a 2-2 flip: rebuild to know the answer
  hides_point,  // stuck at a quad whose reflex corner the new weights hide (see update_by_flips)
};

// Moves the triangulation `rt` (all points visible) to the new weights by Lawson flips: every
// edge whose opposite vertex conflicts with its face (CGAL's perturbed power test, so the result
// is exactly the triangulation a rebuild would give) is flipped, and the four edges around it
// are re-checked. A regular triangulation needs no flip beyond the 2-2 ones when no point
// becomes hidden; when one does, an edge with a non-convex quad (a 3-1 flip would be needed)
// or a collinear hull point above its neighbours' chord shows it and the caller rebuilds
// (Edelsbrunner-Shah 1996: flipping is only guaranteed for incremental insertion). Near the
// solution the weights change little and few edges flip, so this costs a fraction of a rebuild.
// `flipped` records the flips, for undo_flips and patch_neighbour_rows.
// An edge ab that fails the power test (lifted d below the plane of lifted a, b, c) in a quad
// (a, d, b, c) with a reflex corner, say a inside the triangle c d b, proves a hidden: were a on
// the lower hull of the four lifted points, the hull would be the fan of triangles around a, abc
// among them, with d above its plane. So such a stop is reported as hides_point: a line-search
// trial that is rejected for a hidden point anyway needs no rebuild to learn it. On the bench
// problems and the random series every rebuild after a stuck update hid points (face103k: 14;
// 0.13-0.16 s per rebuild at load 4-5).
FlipOutcome update_by_flips(RegularTriangulation& rt, const std::vector<RegularTriangulation::Vertex_handle>& handles,
                     const std::vector<RegularTriangulation::Face_handle>& faces,
                     const std::vector<FaceRecord>& records, const std::vector<Kernel::Point_2>& points,
                     const std::vector<Eigen::Vector2d>& coordinates, const std::vector<double>& weights,
                     std::vector<std::uint8_t>& failing, std::vector<RegularTriangulation::Edge>& stack,
                     std::vector<Flip>& flipped, std::vector<RegularTriangulation::Face_handle>& touched) {
  using Face_handle = RegularTriangulation::Face_handle;
  flipped.clear();
  set_weights(handles, points, weights);
  const auto orientation = rt.geom_traits().orientation_2_object();
  const auto power_side = rt.geom_traits().power_side_of_oriented_power_circle_2_object();
  // Collinear points on the convex hull: the middle one must stay strictly below its neighbours'
  // chord (on it, CGAL's perturbation decides: rebuild).
  {
    auto circulator = rt.incident_vertices(rt.infinite_vertex()), done = circulator;
    std::vector<RegularTriangulation::Vertex_handle> hull;
    do hull.push_back(circulator); while (++circulator != done);
    const std::size_t m = hull.size();
    for (std::size_t k = 0; k < m; ++k) {
      const auto& u = hull[(k + m - 1) % m]->point();
      const auto& v = hull[k]->point();
      const auto& w = hull[(k + 1) % m]->point();
      if (orientation(u.point(), v.point(), w.point()) == CGAL::COLLINEAR && power_side(u, w, v) != CGAL::ON_POSITIVE_SIDE)
        return FlipOutcome::stuck;
    }
  }
  stack.clear();
  mark_failing_edges(rt, faces, records, coordinates, weights, failing);
  for (std::size_t k = 0; k < faces.size(); ++k)
    if (failing[k])
      for (int i = 0; i < 3; ++i)
        if (failing[k] & (1u << i)) stack.emplace_back(faces[k], i);
  const std::size_t max_flips = 20 * handles.size() + 100;
  std::size_t flips = 0;
  while (!stack.empty()) {
    Face_handle f = stack.back().first;
    int i = stack.back().second;
    stack.pop_back();
    Face_handle g = f->neighbor(i);
    if (rt.is_infinite(f)) {
      std::swap(f, g);
      i = f->index(g);
    }
    if (rt.is_infinite(f) || rt.is_infinite(g)) continue;  // hull edge: checked above
    const auto& opposite = g->vertex(g->index(f))->point();
    if (rt.power_test(f, opposite, true) != CGAL::ON_POSITIVE_SIDE) continue;
    // The quad (a, d, b, c) with diagonal ab = edge (f, i) must be strictly convex to flip.
    const auto& a = f->vertex(RegularTriangulation::ccw(i))->point().point();
    const auto& b = f->vertex(RegularTriangulation::cw(i))->point().point();
    const auto& c = f->vertex(i)->point().point();
    const auto& d = opposite.point();
    const CGAL::Orientation side_a = orientation(c, d, a), side_b = orientation(c, d, b);
    if (side_a != CGAL::RIGHT_TURN || side_b != CGAL::LEFT_TURN)
      return side_a == side_b && side_a != CGAL::COLLINEAR ? FlipOutcome::hides_point : FlipOutcome::stuck;
    flipped.push_back({f->vertex(i), g->vertex(g->index(f)), f->vertex(RegularTriangulation::ccw(i))->info(),
                       f->vertex(RegularTriangulation::cw(i))->info()});
    rt.flip(f, i);
    touched.push_back(f);
    touched.push_back(g);
    if (++flips > max_flips) return FlipOutcome::stuck;
    for (int k = 0; k < 3; ++k) {
      stack.emplace_back(f, k);
      stack.emplace_back(g, k);
    }
  }
  return FlipOutcome::regular;
}

// Returns `rt` to the triangulation it was before update_by_flips (a flip is its own inverse on
// the same quad) and its points to `weights`; false if a recorded edge is missing (then `rt` is
// not to be used). Edges are found by their ends: a flip may swap which of its two face objects
// holds which triangle, so recorded faces would not survive the undoing of later flips (that
// corrupted the triangulation in about one test run in three).
bool undo_flips(RegularTriangulation& rt, const std::vector<RegularTriangulation::Vertex_handle>& handles,
                const std::vector<Kernel::Point_2>& points, const std::vector<double>& weights,
                const std::vector<Flip>& flipped, std::vector<RegularTriangulation::Face_handle>& touched) {
  for (auto it = flipped.rbegin(); it != flipped.rend(); ++it) {
    RegularTriangulation::Face_handle f;
    int i = 0;
    if (!rt.is_edge(it->first, it->second, f, i)) return false;
    const RegularTriangulation::Face_handle g = f->neighbor(i);
    rt.flip(f, i);
    touched.push_back(f);
    touched.push_back(g);
  }
  set_weights(handles, points, weights);
  return true;
}

// Regular triangulation of all points from scratch, inserted in `order`.
void rebuild(RegularTriangulation& rt, std::vector<RegularTriangulation::Vertex_handle>& handles,
             const std::vector<Kernel::Point_2>& points, const std::vector<double>& weights,
             const std::vector<std::size_t>& order) {
  rt.clear();
  handles.assign(points.size(), RegularTriangulation::Vertex_handle());
  RegularTriangulation::Face_handle hint;
  for (std::size_t idx : order) {
    auto v = rt.insert(WeightedPoint(points[idx], weights[idx]), hint);
    if (v != RegularTriangulation::Vertex_handle()) {
      v->info() = static_cast<int>(idx);
      handles[idx] = v;
      hint = v->face();
    }
  }
}

// Monotone in the angle of (x, y) over [0, 2 pi), without atan2.
double pseudo_angle(double x, double y) {
  const double p = y / (std::abs(x) + std::abs(y));
  return x < 0 ? 2.0 - p : (y < 0 ? 4.0 + p : p);
}

// The cell of point i straight from its neighbours in the triangulation: around an interior
// vertex the neighbours sorted by angle are consecutive corners of its triangles, so the cell's
// corners are those triangles' power centres, each the meeting point of two consecutive
// neighbours' bisectors, solved in coordinates local to y_i. Clipping by each bisector in turn
// (each cut of the polygon so far) cost a sixth of all instructions of a solve; this is one 2x2
// solve per corner, and it needs no access to the triangulation (walking it from the cells cost a
// cache miss per triangle). The edge on neighbour j's bisector is tagged with j's adjacency slot
// (`first_slot` + its place in the row). False (nothing usable in `cell`) when two consecutive
// neighbours are half a turn or more apart (i is on the convex hull: its cell is unbounded) or
// nearly so (a nearly flat triangle, whose power centre has no accurate coordinates): the caller
// clips instead.
bool cell_from_neighbours(int i, const std::vector<Eigen::Vector2d>& points, const std::vector<double>& weights,
                          const int* row, int count, int first_slot,
                          std::vector<std::pair<double, int>>& ring, Polygon& cell) {
  if (count < 3) return false;
  const Eigen::Vector2d yi = points[i];
  ring.resize(count);
  for (int k = 0; k < count; ++k) {
    const Eigen::Vector2d d = points[row[k]] - yi;
    ring[k] = {pseudo_angle(d.x(), d.y()), k};
  }
  std::sort(ring.begin(), ring.end());
  // Neighbour j's bisector: z.d_j = h_j.
  auto direction = [&](int k) -> Eigen::Vector2d { return points[row[ring[k].second]] - yi; };
  auto height = [&](int k, const Eigen::Vector2d& d) {
    return 0.5 * (d.squaredNorm() - (weights[row[ring[k].second]] - weights[i]));
  };
  cell.clear();
  int prev = count - 1;
  Eigen::Vector2d d_prev = direction(prev);
  double h_prev = height(prev, d_prev);
  for (int k = 0; k < count; prev = k++) {
    const Eigen::Vector2d d = direction(k);
    const double h = height(k, d);
    const double det = d_prev.x() * d.y() - d_prev.y() * d.x();
    if (!(det > 0 && det * det > 1e-24 * d_prev.squaredNorm() * d.squaredNorm())) return false;
    // The corner between neighbours prev and k starts the edge on k's bisector.
    const double inverse = 1.0 / det;
    cell.push({(h_prev * d.y() - h * d_prev.y()) * inverse, (d_prev.x() * h - d.x() * h_prev) * inverse},
              first_slot + ring[k].second);
    d_prev = d;
    h_prev = h;
  }
  return true;
}

// coefficients[k] for the slot k = (i, j) from both sides' facet lengths, so that J is exactly
// symmetric. Rows are sorted, so visiting the rows j in order and in each the neighbours i < j
// meets row i's slots above its diagonal in order: a cursor per row finds the back slot (j, i)
// without a search. One serial pass per edge; the parallel per-slot binary search it replaces
// cost 4.7% of face103k's solve (cache misses into the neighbour's row).
void symmetric_coefficients(const std::vector<Eigen::Vector2d>& points, const std::vector<double>& facet_lengths,
                            PowerEvaluation& out, std::vector<int>& cursor) {
  const int n = static_cast<int>(points.size());
  cursor.resize(n);
  for (int i = 0; i < n; ++i)
    cursor[i] = static_cast<int>(std::upper_bound(out.neighbours.begin() + out.offsets[i],
                                                  out.neighbours.begin() + out.offsets[i + 1], i) -
                                 out.neighbours.begin());
  for (int j = 0; j < n; ++j) {
    for (int k = out.offsets[j]; k < out.offsets[j + 1]; ++k) {
      const int i = out.neighbours[k];
      if (i >= j) break;
      const int back = cursor[i]++;  // the slot (i, j)
      const double length = 0.5 * (facet_lengths[back] + facet_lengths[k]);
      out.coefficients[back] = out.coefficients[k] = length / (2.0 * (points[j] - points[i]).norm());
    }
  }
}

// The neighbour graph in CSR (rows unsorted) by a serial walk over the edges: after a rebuild,
// or flips too many for patch_neighbour_rows to be faster.
void neighbour_rows_from_edges(const RegularTriangulation& rt, int n, PowerEvaluation& out, std::vector<int>& degree,
                               std::vector<std::pair<int, int>>& edges) {
  degree.assign(n, 0);
  edges.clear();
  if (rt.dimension() >= 1) {
    for (auto e = rt.finite_edges_begin(); e != rt.finite_edges_end(); ++e) {
      const int a = e->first->vertex(RegularTriangulation::cw(e->second))->info();
      const int b = e->first->vertex(RegularTriangulation::ccw(e->second))->info();
      edges.emplace_back(a, b);
      ++degree[a];
      ++degree[b];
    }
  }
  out.offsets.assign(n + 1, 0);
  for (int i = 0; i < n; ++i) out.offsets[i + 1] = out.offsets[i] + degree[i];
  out.neighbours.resize(out.offsets[n]);
  std::vector<int>& fill = degree;  // reused as the fill cursor
  for (int i = 0; i < n; ++i) fill[i] = out.offsets[i];
  for (const auto& [a, b] : edges) {
    out.neighbours[fill[a]++] = b;
    out.neighbours[fill[b]++] = a;
  }
}

// The sorted neighbour rows after `flips` from the sorted rows (`offsets`, `neighbours`) of the
// triangulation they started from. Near the solution a flip update changes a few hundred of
// ~310k edges, and walking all edges of the triangulation (pointer chasing through the faces, a
// scattered write per end) cost 5% of a face103k solve; this is two sequential copies. (Reading
// the changed rows from the triangulation around their vertices instead of sorting the changes
// was measured 2-3x slower: 109-125 ms per face103k solve against 46-48.) An edge
// flipped away and back by later flips nets out. `changes` is scratch. False when a removed edge
// is not in its row (the rows are not the flips' start): `out` is then to be rebuilt.
bool patch_neighbour_rows(const std::vector<int>& offsets, const std::vector<int>& neighbours, const std::vector<Flip>& flips,
                          std::vector<std::pair<std::pair<int, int>, int>>& changes, PowerEvaluation& out) {
  const int n = static_cast<int>(offsets.size()) - 1;
  // ((row, column), +1 added / -1 removed), both directions of each edge; summed per entry.
  changes.clear();
  for (const Flip& flip : flips) {
    const int c = flip.first->info(), d = flip.second->info();
    changes.push_back({{flip.old_a, flip.old_b}, -1});
    changes.push_back({{flip.old_b, flip.old_a}, -1});
    changes.push_back({{c, d}, +1});
    changes.push_back({{d, c}, +1});
  }
  std::sort(changes.begin(), changes.end());
  std::size_t net = 0;
  for (std::size_t k = 0; k < changes.size();) {
    std::size_t end = k;
    int sum = 0;
    while (end < changes.size() && changes[end].first == changes[k].first) sum += changes[end++].second;
    if (sum != 0) changes[net++] = {changes[k].first, sum};
    k = end;
  }
  changes.resize(net);
  out.offsets.resize(n + 1);
  out.offsets[0] = 0;
  for (int i = 0, c = 0; i < n; ++i) {
    int degree = offsets[i + 1] - offsets[i];
    for (; c < static_cast<int>(net) && changes[c].first.first == i; ++c) degree += changes[c].second;
    out.offsets[i + 1] = out.offsets[i] + degree;
  }
  out.neighbours.resize(out.offsets[n]);
  std::size_t c = 0;
  for (int i = 0; i < n; ++i) {
    const int* row = neighbours.data() + offsets[i];
    const int* row_end = neighbours.data() + offsets[i + 1];
    int* dst = out.neighbours.data() + out.offsets[i];
    if (c == net || changes[c].first.first != i) {
      std::copy(row, row_end, dst);
      continue;
    }
    // Merge the sorted row with this row's sorted changes: skip removed entries, insert added ones.
    for (; c < net && changes[c].first.first == i; ++c) {
      const int j = changes[c].first.second;
      while (row != row_end && *row < j) *dst++ = *row++;
      if (changes[c].second > 0) {
        *dst++ = j;
      } else {
        if (row == row_end || *row != j) return false;
        ++row;
      }
    }
    dst = std::copy(row, row_end, dst);
    if (dst != out.neighbours.data() + out.offsets[i + 1]) return false;
  }
  return true;
}

}  // namespace

PowerDiagramEngine::PowerDiagramEngine(const std::vector<Eigen::Vector2d>& points, const ConvexDomain& domain)
    : impl_(std::make_unique<Impl>()) {
  Impl& s = *impl_;
  s.points = points;
  s.domain = domain;
  s.cgal_points.reserve(points.size());
  for (const auto& p : points) s.cgal_points.emplace_back(p.x(), p.y());
  s.order.resize(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) s.order[i] = i;
  using SortTraits = CGAL::Spatial_sort_traits_adapter_2<
      Kernel, CGAL::Pointer_property_map<Kernel::Point_2>::const_type>;
  CGAL::spatial_sort(s.order.begin(), s.order.end(),
                     SortTraits(CGAL::make_property_map(std::as_const(s.cgal_points))));
}

PowerDiagramEngine::~PowerDiagramEngine() = default;

int PowerDiagramEngine::rebuilds() const { return impl_->rebuilds; }

// The regular triangulation for `weights`: by flips from the current one when possible, else
// rebuilt (and then current when it hides no point).
const RegularTriangulation* PowerDiagramEngine::Impl::triangulate(const std::vector<double>& weights,
                                                                   bool reject_hidden) {
  Impl& s = *this;
  const int n = static_cast<int>(s.points.size());
  if (s.reusable) {
    RegularTriangulation& rt = s.tri[s.current];
    const FlipOutcome outcome = update_by_flips(rt, s.handles[s.current], s.faces[s.current], s.records[s.current],
                                                s.cgal_points, s.points, weights, s.failing, s.stack, s.flipped,
                                                s.touched);
    if (outcome == FlipOutcome::regular) {
      refresh_records(rt, s.touched, s.records[s.current]);
      ++s.flip_updates;
      s.from_flips = s.committed = true;
      s.current_weights = weights;
      return &rt;
    }
    s.reusable = undo_flips(rt, s.handles[s.current], s.cgal_points, s.current_weights, s.flipped, s.touched);
    if (s.reusable) refresh_records(rt, s.touched, s.records[s.current]);
    s.touched.clear();
    if (outcome == FlipOutcome::hides_point && reject_hidden) {
      s.from_flips = s.committed = false;
      return nullptr;
    }
  }
  ++s.rebuilds;
  const int other = s.reusable ? 1 - s.current : s.current;
  RegularTriangulation& rt = s.tri[other];
  rebuild(rt, s.handles[other], s.cgal_points, weights, s.order);
  s.faces[other].clear();
  for (auto f = rt.all_faces_begin(); f != rt.all_faces_end(); ++f) s.faces[other].push_back(f);
  record_all_faces(rt, s.faces[other], s.records[other]);
  s.from_flips = s.committed = false;
  if (rt.dimension() == 2 && rt.number_of_hidden_vertices() == 0 && static_cast<int>(rt.number_of_vertices()) == n) {
    s.current = other;
    s.reusable = s.committed = true;
    s.current_weights = weights;
  }
  return &rt;
}

void PowerDiagramEngine::evaluate(const std::vector<double>& weights, PowerEvaluation& out, bool reject_hidden) {
  Impl& s = *impl_;
  const int n = static_cast<int>(s.points.size());
  Timer triangulation_timer;

  // --- regular triangulation: combinatorics only ---
  const RegularTriangulation* triangulation = s.triangulate(weights, reject_hidden);
  // nullptr: the flips proved some point hidden, how many is not known (1 stands for "some").
  out.hidden_points = triangulation ? n - static_cast<int>(triangulation->number_of_vertices()) : 1;
  if (reject_hidden && out.hidden_points > 0) {
    out.empty_cells = out.hidden_points;
    out.areas.assign(n, 0.0);
    out.centroids.assign(s.points.begin(), s.points.end());
    out.offsets.assign(n + 1, 0);
    out.neighbours.clear();
    out.coefficients.clear();
    triangulation_seconds_ += triangulation_timer.seconds();
    return;
  }
  const RegularTriangulation& rt = *triangulation;
  s.present.assign(n, 0);
  for (auto v = rt.finite_vertices_begin(); v != rt.finite_vertices_end(); ++v) s.present[v->info()] = 1;
  // Past about n/6 flips (the first damped steps) sorting their changes costs more than the walk:
  // face103k, 31.5k flips: 13-14 ms patched, 8 ms walked; 12.6k flips: 6 ms patched.
  const bool patch = s.from_flips && s.flipped.size() <= static_cast<std::size_t>(n / 6);
  if (!(patch && patch_neighbour_rows(s.row_offsets, s.row_neighbours, s.flipped, s.row_changes, out)))
    neighbour_rows_from_edges(rt, n, out, s.degree, s.edges);
  triangulation_seconds_ += triangulation_timer.seconds();

  // --- per-cell clipping and integration, in parallel ---
  Timer integration_timer;
  out.areas.assign(n, 0.0);
  out.centroids.resize(n);
  s.facet_lengths.assign(out.offsets[n], 0.0);
  out.coefficients.resize(out.offsets[n]);
  const Box2 box = s.domain.bounds();
  const ConvexDomain* polygon = s.domain.is_box() ? nullptr : &s.domain;
  tbb::parallel_for(tbb::blocked_range<int>(0, n), [&](const tbb::blocked_range<int>& range) {
    Polygon a_poly, b_poly;
    std::vector<std::pair<double, int>> ring;
    for (int i = range.begin(); i != range.end(); ++i) {
      const int begin = out.offsets[i], end = out.offsets[i + 1];
      std::sort(out.neighbours.begin() + begin, out.neighbours.begin() + end);
      const Eigen::Vector2d yi = s.points[i];
      out.centroids[i] = yi;
      if (!s.present[i]) continue;
      // Local coordinates z = x - y_i keep the precision of tiny cells far from the origin.
      Polygon* cur = &a_poly;
      Polygon* next = &b_poly;
      const bool from_ring = rt.dimension() == 2 &&
                             cell_from_neighbours(i, s.points, weights, out.neighbours.data() + begin, end - begin, begin, ring, *cur);
      if (from_ring) {
        clip_to_box(box, yi, cur, next);
      } else {
        cur->clear();
        for (int c = 0; c < 4; ++c) cur->push(box.corner(c) - yi, -1);
        for (int k = begin; k < end && !cur->vertex.empty(); ++k) {
          const int j = out.neighbours[k];
          const Eigen::Vector2d d = s.points[j] - yi;
          // |z|^2 - w_i <= |z - d|^2 - w_j  <=>  2 z.d <= |d|^2 - (w_j - w_i)
          if (clip_polygon(*cur, d, 0.5 * (d.squaredNorm() - (weights[j] - weights[i])), k, *next)) std::swap(cur, next);
        }
      }
      if (polygon) clip_to_polygon(*polygon, yi, cur, next);
      const std::size_t m = cur->vertex.size();
      double twice_area = 0;
      Eigen::Vector2d moment = Eigen::Vector2d::Zero();
      for (std::size_t k = 0; k < m; ++k) {
        const Eigen::Vector2d& p = cur->vertex[k];
        const Eigen::Vector2d& q = cur->vertex[k + 1 == m ? 0 : k + 1];
        const double cross = p.x() * q.y() - p.y() * q.x();
        twice_area += cross;
        moment += cross * (p + q);
        if (cur->tag[k] >= 0) s.facet_lengths[cur->tag[k]] = (q - p).norm();
      }
      if (twice_area > 0) {
        out.areas[i] = 0.5 * twice_area;
        out.centroids[i] = yi + moment / (3.0 * twice_area);
      }
    }
  });
  if (s.committed) {
    s.row_offsets = out.offsets;  // sorted by now
    s.row_neighbours = out.neighbours;
  }
  symmetric_coefficients(s.points, s.facet_lengths, out, s.degree);
  out.empty_cells = 0;
  for (int i = 0; i < n; ++i)
    if (out.areas[i] <= 0) ++out.empty_cells;
  integration_seconds_ += integration_timer.seconds();
}

std::vector<int> hilbert_order(const std::vector<Eigen::Vector2d>& points) {
  std::vector<Kernel::Point_2> cgal_points;
  cgal_points.reserve(points.size());
  for (const auto& p : points) cgal_points.emplace_back(p.x(), p.y());
  std::vector<std::size_t> order(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) order[i] = i;
  using SortTraits = CGAL::Spatial_sort_traits_adapter_2<
      Kernel, CGAL::Pointer_property_map<Kernel::Point_2>::const_type>;
  CGAL::hilbert_sort(order.begin(), order.end(), SortTraits(CGAL::make_property_map(std::as_const(cgal_points))),
                     CGAL::Hilbert_sort_median_policy());
  return std::vector<int>(order.begin(), order.end());
}

std::vector<int> nearest_sites(const std::vector<Eigen::Vector2d>& sites, const std::vector<Eigen::Vector2d>& queries) {
  using DelaunayVertex = CGAL::Triangulation_vertex_base_with_info_2<int, Kernel>;
  using DelaunayTds = CGAL::Triangulation_data_structure_2<DelaunayVertex>;
  using Delaunay = CGAL::Delaunay_triangulation_2<Kernel, DelaunayTds>;
  std::vector<std::pair<Kernel::Point_2, int>> indexed;
  indexed.reserve(sites.size());
  for (std::size_t i = 0; i < sites.size(); ++i) indexed.emplace_back(Kernel::Point_2(sites[i].x(), sites[i].y()), static_cast<int>(i));
  Delaunay dt(indexed.begin(), indexed.end());  // spatially sorted range insertion
  std::vector<int> nearest(queries.size(), 0);
  if (dt.number_of_vertices() == 0) return nearest;
  Delaunay::Face_handle hint;
  for (std::size_t q = 0; q < queries.size(); ++q) {
    const auto v = dt.nearest_vertex(Kernel::Point_2(queries[q].x(), queries[q].y()), hint);
    nearest[q] = v->info();
    hint = v->face();
  }
  return nearest;
}

Eigen::SparseMatrix<double> assemble_area_jacobian(const PowerEvaluation& evaluation) {
  const int n = static_cast<int>(evaluation.areas.size());
  Eigen::SparseMatrix<double> jacobian(n, n);
  jacobian.reserve(Eigen::VectorXi::Constant(n, 1) +
                   Eigen::Map<const Eigen::VectorXi>(evaluation.offsets.data() + 1, n) -
                   Eigen::Map<const Eigen::VectorXi>(evaluation.offsets.data(), n));
  for (int i = 0; i < n; ++i) {
    double diagonal = 0;
    for (int k = evaluation.offsets[i]; k < evaluation.offsets[i + 1]; ++k) {
      jacobian.insert(evaluation.neighbours[k], i) = -evaluation.coefficients[k];
      diagonal += evaluation.coefficients[k];
    }
    jacobian.insert(i, i) = diagonal;
  }
  jacobian.makeCompressed();
  return jacobian;
}

}  // namespace detail

PowerCells compute_power_cells(const std::vector<Eigen::Vector2d>& points,
                               const std::vector<double>& weights, const ConvexDomain& domain,
                               bool with_jacobian) {
  detail::PowerDiagramEngine engine(points, domain);
  detail::PowerEvaluation evaluation;
  engine.evaluate(weights, evaluation);
  PowerCells cells;
  cells.areas = std::move(evaluation.areas);
  cells.centroids = std::move(evaluation.centroids);
  cells.empty_cells = evaluation.empty_cells;
  if (with_jacobian) {
    evaluation.areas.assign(cells.areas.size(), 0.0);  // only its size is read
    cells.area_jacobian = detail::assemble_area_jacobian(evaluation);
  }
  return cells;
}

}  // namespace otquad
