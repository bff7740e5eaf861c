#include "core/mesh/validate.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <string>

#include "core/common/errors.h"
#include "core/mesh/parameterization_check.h"

namespace otquad {

bool ValidationReport::is_valid_disk() const {
  return std::none_of(issues.begin(), issues.end(),
                      [](const ValidationIssue& i) { return i.severity == Severity::error; });
}

namespace {

constexpr std::size_t kMaxListed = 10;  // offending ids listed per issue
constexpr std::size_t kMaxSizesInMessage = 8;

// Items grouped by an integer key in [0, num_keys): a counting sort, O(keys + items). All the
// tables below are built this way instead of a global sort or a map per edge, so validation stays
// linear on large meshes.
struct Buckets {
  std::vector<int> offsets;  // num_keys + 1
  std::vector<int> items;
  int begin(int key) const { return offsets[key]; }
  int end(int key) const { return offsets[key + 1]; }
};

template <class KeyOf>
Buckets bucket_by(int num_keys, int num_items, KeyOf key_of, const std::vector<char>& include) {
  Buckets b;
  b.offsets.assign(num_keys + 1, 0);
  for (int i = 0; i < num_items; ++i)
    if (include[i]) ++b.offsets[key_of(i) + 1];
  for (int k = 0; k < num_keys; ++k) b.offsets[k + 1] += b.offsets[k];
  b.items.resize(b.offsets[num_keys]);
  std::vector<int> cursor(b.offsets.begin(), b.offsets.end() - 1);
  for (int i = 0; i < num_items; ++i)
    if (include[i]) b.items[cursor[key_of(i)]++] = i;
  return b;
}

class UnionFind {
 public:
  explicit UnionFind(int n) : parent_(n) { std::iota(parent_.begin(), parent_.end(), 0); }
  int find(int x) {
    while (parent_[x] != x) x = parent_[x] = parent_[parent_[x]];
    return x;
  }
  void unite(int a, int b) {
    a = find(a);
    b = find(b);
    if (a != b) parent_[std::max(a, b)] = std::min(a, b);
  }

 private:
  std::vector<int> parent_;
};

// Collects offending ids: counts all, keeps the first kMaxListed.
struct Offenders {
  long count = 0;
  std::vector<int> vertices, faces;
  void add_face(int f) {
    if (faces.size() < kMaxListed) faces.push_back(f);
  }
  void add_vertex(int v) {
    if (vertices.size() < kMaxListed) vertices.push_back(v);
  }
};

std::string plural(long n, const char* one, const char* many) {
  return std::to_string(n) + " " + (n == 1 ? one : many);
}

std::string list_sizes(std::vector<long> sizes) {
  std::sort(sizes.rbegin(), sizes.rend());
  std::string s;
  for (std::size_t i = 0; i < sizes.size() && i < kMaxSizesInMessage; ++i) {
    if (i) s += ", ";
    s += std::to_string(sizes[i]);
  }
  if (sizes.size() > kMaxSizesInMessage) s += ", ...";
  return s;
}

void add_issue(ValidationReport& report, const char* code, Severity severity, std::string message,
               Offenders offenders) {
  ValidationIssue issue;
  issue.code = code;
  issue.severity = severity;
  issue.message = std::move(message);
  issue.count = offenders.count;
  issue.vertices = std::move(offenders.vertices);
  issue.faces = std::move(offenders.faces);
  report.issues.push_back(std::move(issue));
}

bool finite(const Eigen::Vector3d& p) { return std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z()); }

// Exactly zero area: the cross product vanishes, i.e. all three coordinate-plane projections are
// exactly collinear (their 2D orientations are the cross product's components).
bool zero_area(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  auto proj = [](const Eigen::Vector3d& p, int i, int j) { return Eigen::Vector2d(p[i], p[j]); };
  for (const auto& [i, j] : {std::pair{0, 1}, std::pair{1, 2}, std::pair{2, 0}})
    if (orient2d_exact(proj(a, i, j), proj(b, i, j), proj(c, i, j)) != 0) return false;
  return true;
}

}  // namespace

ValidationReport validate_mesh(const PolygonSoup& soup) {
  ValidationReport report;
  const int nv = soup.num_vertices();
  const int nf = soup.num_faces();
  const int nc = static_cast<int>(soup.face_indices.size());  // corners
  report.num_vertices = nv;
  report.num_faces = nf;
  const auto& idx = soup.face_indices;
  const auto& off = soup.face_offsets;

  // --- Per-face checks. `usable` faces (indices in range, no repeated vertex) enter topology. ---
  std::vector<char> usable(nf, 1);
  std::vector<char> referenced(nv, 0);
  Offenders out_of_range, not_triangle, degenerate, non_finite;
  for (int f = 0; f < nf; ++f) {
    const int size = soup.face_size(f);
    bool in_range = true;
    for (int c = off[f]; c < off[f + 1]; ++c)
      if (idx[c] < 0 || idx[c] >= nv) in_range = false;
    if (!in_range) {
      ++out_of_range.count;
      out_of_range.add_face(f);
      usable[f] = 0;
      continue;
    }
    for (int c = off[f]; c < off[f + 1]; ++c) referenced[idx[c]] = 1;
    if (size != 3) {
      ++not_triangle.count;
      not_triangle.add_face(f);
    }
    bool repeats = false;
    for (int c = off[f]; c < off[f + 1] && !repeats; ++c)
      for (int d = c + 1; d < off[f + 1]; ++d)
        if (idx[c] == idx[d]) repeats = true;
    if (repeats) usable[f] = 0;
    if (repeats || (size == 3 && zero_area(soup.positions[idx[off[f]]], soup.positions[idx[off[f] + 1]],
                                           soup.positions[idx[off[f] + 2]]))) {
      ++degenerate.count;
      degenerate.add_face(f);
    }
  }
  for (int v = 0; v < nv; ++v)
    if (!finite(soup.positions[v])) {
      ++non_finite.count;
      non_finite.add_vertex(v);
    }
  report.referenced_vertices = static_cast<int>(std::count(referenced.begin(), referenced.end(), 1));

  if (out_of_range.count)
    add_issue(report, "index-out-of-range", Severity::error,
              plural(out_of_range.count, "face names", "faces name") + " a vertex id outside 0.." +
                  std::to_string(nv - 1) + " (" + plural(nv, "vertex", "vertices") + " in the file)",
              out_of_range);
  if (not_triangle.count)
    add_issue(report, "not-triangle", Severity::error,
              plural(not_triangle.count, "face is not a triangle", "faces are not triangles"), not_triangle);
  if (non_finite.count)
    add_issue(report, "nan-coordinate", Severity::error,
              plural(non_finite.count, "vertex has", "vertices have") + " a NaN or infinite coordinate", non_finite);

  // Corner c of face f: half-edge idx[c] -> idx[next(c)].
  std::vector<int> corner_face(nc);
  std::vector<char> corner_usable(nc);
  for (int f = 0; f < nf; ++f)
    for (int c = off[f]; c < off[f + 1]; ++c) {
      corner_face[c] = f;
      corner_usable[c] = usable[f];
    }
  auto next = [&](int c) { return c + 1 < off[corner_face[c] + 1] ? c + 1 : off[corner_face[c]]; };
  auto head = [&](int c) { return idx[next(c)]; };

  // --- duplicate-face: same vertex set, found among triangles bucketed by their smallest vertex.
  {
    std::vector<char> is_tri(nf);
    for (int f = 0; f < nf; ++f) is_tri[f] = usable[f] && soup.face_size(f) == 3;
    auto sorted = [&](int f) {
      std::array<int, 3> t{idx[off[f]], idx[off[f] + 1], idx[off[f] + 2]};
      std::sort(t.begin(), t.end());
      return t;
    };
    const Buckets by_min = bucket_by(nv, nf, [&](int f) { return sorted(f)[0]; }, is_tri);
    Offenders duplicate;
    std::vector<std::pair<std::array<int, 3>, int>> group;
    for (int v = 0; v < nv; ++v) {
      if (by_min.end(v) - by_min.begin(v) < 2) continue;
      group.clear();
      for (int i = by_min.begin(v); i < by_min.end(v); ++i) group.push_back({sorted(by_min.items[i]), by_min.items[i]});
      std::sort(group.begin(), group.end());
      for (std::size_t i = 1; i < group.size(); ++i)
        if (group[i].first == group[i - 1].first) {
          ++duplicate.count;
          duplicate.add_face(group[i].second);
        }
    }
    std::sort(duplicate.faces.begin(), duplicate.faces.end());
    if (degenerate.count)
      add_issue(report, "degenerate-face", Severity::error,
                plural(degenerate.count, "face has", "faces have") + " zero area or a repeated vertex", degenerate);
    if (duplicate.count)
      add_issue(report, "duplicate-face", Severity::error,
                plural(duplicate.count, "face repeats", "faces repeat") + " the vertex set of an earlier face",
                duplicate);
  }

  // --- Edge table: corners bucketed by the smaller end of their half-edge, grouped by the other.
  const Buckets by_min = bucket_by(nv, nc, [&](int c) { return std::min(idx[c], head(c)); }, corner_usable);
  UnionFind fans(nc);             // corners around one vertex, joined across shared edges
  UnionFind boundary_graph(nv);   // vertices joined by boundary edges
  std::vector<char> on_boundary(nv, 0);
  std::vector<int> boundary_edges_at(nv, 0);  // boundary edges per smaller vertex (summed per loop)
  Offenders non_manifold_edge, orientation;
  long num_edges = 0;
  std::vector<std::pair<int, int>> uses;  // (other vertex, corner)
  for (int a = 0; a < nv; ++a) {
    uses.clear();
    for (int i = by_min.begin(a); i < by_min.end(a); ++i) {
      const int c = by_min.items[i];
      uses.push_back({idx[c] == a ? head(c) : idx[c], c});
    }
    std::sort(uses.begin(), uses.end());
    for (std::size_t i = 0; i < uses.size();) {
      std::size_t j = i;
      while (j < uses.size() && uses[j].first == uses[i].first) ++j;
      const int b = uses[i].first;
      const std::size_t n = j - i;
      ++num_edges;
      if (n == 1) {
        boundary_graph.unite(a, b);
        on_boundary[a] = on_boundary[b] = 1;
        ++boundary_edges_at[a];
      } else if (n == 2) {
        if (idx[uses[i].second] == idx[uses[i + 1].second]) {
          ++orientation.count;
          orientation.add_vertex(a);
          orientation.add_vertex(b);
          orientation.add_face(corner_face[uses[i].second]);
          orientation.add_face(corner_face[uses[i + 1].second]);
        }
      } else {
        ++non_manifold_edge.count;
        non_manifold_edge.add_vertex(a);
        non_manifold_edge.add_vertex(b);
        for (std::size_t k = i; k < j; ++k) non_manifold_edge.add_face(corner_face[uses[k].second]);
      }
      // The faces on this edge are neighbours in the fans of both of its ends.
      auto corner_at = [&](int c, int v) { return idx[c] == v ? c : next(c); };
      for (std::size_t k = i + 1; k < j; ++k) {
        fans.unite(corner_at(uses[i].second, a), corner_at(uses[k].second, a));
        fans.unite(corner_at(uses[i].second, b), corner_at(uses[k].second, b));
      }
      i = j;
    }
  }
  if (non_manifold_edge.count)
    add_issue(report, "non-manifold-edge", Severity::error,
              plural(non_manifold_edge.count, "edge is", "edges are") + " shared by 3 or more faces",
              non_manifold_edge);

  // --- non-manifold-vertex: the corners at a vertex must form a single fan.
  bool orientable_manifold = false;
  {
    const Buckets by_vertex = bucket_by(nv, nc, [&](int c) { return idx[c]; }, corner_usable);
    Offenders non_manifold_vertex;
    std::vector<int> roots;
    for (int v = 0; v < nv; ++v) {
      roots.clear();
      for (int i = by_vertex.begin(v); i < by_vertex.end(v); ++i) roots.push_back(fans.find(by_vertex.items[i]));
      std::sort(roots.begin(), roots.end());
      if (std::unique(roots.begin(), roots.end()) - roots.begin() > 1) {
        ++non_manifold_vertex.count;
        non_manifold_vertex.add_vertex(v);
      }
    }
    if (non_manifold_vertex.count)
      add_issue(report, "non-manifold-vertex", Severity::error,
                plural(non_manifold_vertex.count, "vertex has", "vertices have") +
                    " faces that do not form one edge-connected fan (e.g. a bow-tie)",
                non_manifold_vertex);
    if (orientation.count)
      add_issue(report, "orientation", Severity::error,
                plural(orientation.count, "edge is", "edges are") +
                    " used twice in the same direction (inconsistent face orientation)",
                orientation);
    orientable_manifold = non_manifold_vertex.count == 0 && non_manifold_edge.count == 0 && orientation.count == 0;
  }

  // --- components (vertices joined by faces), counted over vertices of usable faces.
  std::vector<char> in_topology(nv, 0);
  long topo_faces = 0;
  UnionFind pieces(nv);
  for (int f = 0; f < nf; ++f) {
    if (!usable[f]) continue;
    ++topo_faces;
    for (int c = off[f]; c < off[f + 1]; ++c) {
      in_topology[idx[c]] = 1;
      pieces.unite(idx[off[f]], idx[c]);
    }
  }
  {
    std::vector<long> faces_in(nv, 0);
    for (int f = 0; f < nf; ++f)
      if (usable[f]) ++faces_in[pieces.find(idx[off[f]])];
    std::vector<long> sizes;
    Offenders small_pieces;
    int largest_root = -1;
    for (int v = 0; v < nv; ++v)
      if (in_topology[v] && pieces.find(v) == v) {
        sizes.push_back(faces_in[v]);
        if (largest_root < 0 || faces_in[v] > faces_in[largest_root]) largest_root = v;
      }
    report.components = static_cast<int>(sizes.size());
    if (sizes.size() > 1) {
      // List one face of each component but the largest.
      std::vector<char> listed(nv, 0);
      for (int f = 0; f < nf; ++f) {
        if (!usable[f]) continue;
        const int r = pieces.find(idx[off[f]]);
        if (r != largest_root && !listed[r]) {
          listed[r] = 1;
          small_pieces.add_face(f);
        }
      }
      small_pieces.count = static_cast<long>(sizes.size());
      add_issue(report, "components", Severity::error,
                std::to_string(sizes.size()) + " connected components (a disk has 1); sizes in faces: " +
                    list_sizes(sizes),
                small_pieces);
    }
  }

  // --- boundary-loops: components of the boundary-edge graph.
  {
    std::vector<long> edges_in(nv, 0);
    for (int v = 0; v < nv; ++v)
      if (boundary_edges_at[v]) edges_in[boundary_graph.find(v)] += boundary_edges_at[v];
    std::vector<long> lengths;
    Offenders loops;
    for (int v = 0; v < nv; ++v)
      if (on_boundary[v] && boundary_graph.find(v) == v) {
        lengths.push_back(edges_in[v]);
        loops.add_vertex(v);
      }
    report.boundary_loops = static_cast<int>(lengths.size());
    loops.count = static_cast<long>(lengths.size());
    if (lengths.empty() && topo_faces > 0)
      add_issue(report, "boundary-loops", Severity::error,
                "no boundary loop: the surface is closed (a disk has exactly 1)", loops);
    else if (lengths.size() > 1)
      add_issue(report, "boundary-loops", Severity::error,
                std::to_string(lengths.size()) + " boundary loops (a disk has 1); lengths in edges: " +
                    list_sizes(lengths) + "; one vertex of each is listed",
                loops);
  }

  // --- euler-characteristic over the vertices, edges and faces that enter topology.
  const long chi = std::count(in_topology.begin(), in_topology.end(), 1) - num_edges + topo_faces;
  report.euler_characteristic = static_cast<int>(chi);
  if (orientable_manifold && report.components > 0) {
    // Orientable manifold: each component i has chi_i = 2 - 2 g_i - b_i, so the total genus is
    // (2 C - chi - loops) / 2.
    report.genus = static_cast<int>((2L * report.components - chi - report.boundary_loops) / 2);
  }
  if (chi != 1 && topo_faces > 0) {
    std::string message = "Euler characteristic " + std::to_string(chi) + " (a disk has 1): ";
    if (report.genus)
      message += "genus " + std::to_string(*report.genus) + " with " +
                 plural(report.boundary_loops, "boundary loop", "boundary loops") +
                 (report.components > 1 ? " over " + std::to_string(report.components) + " components" : "");
    else
      message += "genus undefined (not an orientable manifold)";
    Offenders none;
    none.count = 1;
    add_issue(report, "euler-characteristic", Severity::error, message, none);
  }

  // --- warnings.
  {
    Offenders unused;
    for (int v = 0; v < nv; ++v)
      if (!referenced[v]) {
        ++unused.count;
        unused.add_vertex(v);
      }
    if (unused.count)
      add_issue(report, "unreferenced-vertex", Severity::warning,
                plural(unused.count, "vertex is", "vertices are") + " not used by any face (ignored)", unused);
  }
  return report;
}

TriMesh to_tri_mesh(const PolygonSoup& soup, std::vector<int>* input_vertex) {
  const int nv = soup.num_vertices();
  std::vector<int> new_id(nv, -1);
  TriMesh mesh;
  mesh.faces.reserve(soup.num_faces());
  std::vector<int> old_id;
  for (int f = 0; f < soup.num_faces(); ++f) {
    if (soup.face_size(f) != 3)
      throw InputError("not-triangle", "face " + std::to_string(f) + " has " + std::to_string(soup.face_size(f)) +
                                           " vertices; validate the mesh first");
    std::array<int, 3> t{};
    for (int k = 0; k < 3; ++k) {
      const int v = soup.face_indices[soup.face_offsets[f] + k];
      if (v < 0 || v >= nv)
        throw InputError("index-out-of-range", "face " + std::to_string(f) + " names vertex " + std::to_string(v) +
                                                   " of " + std::to_string(nv) + "; validate the mesh first");
      if (new_id[v] < 0) {
        new_id[v] = static_cast<int>(old_id.size());
        old_id.push_back(v);
      }
      t[k] = new_id[v];
    }
    mesh.faces.push_back(t);
  }
  // Keep the input's vertex order among the referenced vertices (first-use order would shuffle
  // it, which makes output files harder to compare with the input).
  std::vector<int> order = old_id;
  std::sort(order.begin(), order.end());
  for (int i = 0; i < static_cast<int>(order.size()); ++i) new_id[order[i]] = i;
  for (auto& t : mesh.faces)
    for (int& v : t) v = new_id[old_id[v]];
  mesh.positions.reserve(order.size());
  for (int v : order) mesh.positions.push_back(soup.positions[v]);
  if (input_vertex) *input_vertex = std::move(order);
  return mesh;
}

PolygonSoup to_polygon_soup(const TriMesh& mesh) {
  PolygonSoup soup;
  soup.positions = mesh.positions;
  for (const auto& t : mesh.faces) {
    soup.face_indices.insert(soup.face_indices.end(), t.begin(), t.end());
    soup.face_offsets.push_back(static_cast<int>(soup.face_indices.size()));
  }
  return soup;
}

}  // namespace otquad
