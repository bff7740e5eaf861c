#include "core/conformal/refine.h"

#include <algorithm>
#include <span>
#include <unordered_map>

#include "core/common/errors.h"

namespace otquad::conformal_detail {

namespace {

// Vertex -> incident faces, kept up to date through the splits (the number of splits is small, so
// a full topology rebuild per split would dominate on large meshes). Compressed rows, with a copy
// per vertex whose faces changed: one list per vertex cost ~0.1 s of allocations per use at 221k
// vertices.
class FaceIncidence {
 public:
  explicit FaceIncidence(const TriMesh& mesh) : num_vertices_(mesh.num_vertices()) {
    VertexFaces built = vertex_faces(mesh);
    start_ = std::move(built.offsets);
    faces_ = std::move(built.faces);
  }
  std::span<const int> faces_of(int v) const {
    if (const auto it = changed_.find(v); it != changed_.end()) return it->second;
    if (v >= static_cast<int>(start_.size()) - 1) return {};
    return {faces_.data() + start_[v], faces_.data() + start_[v + 1]};
  }
  void add_vertex() { changed_[num_vertices_++]; }
  void add(int v, int f) { own(v).push_back(f); }
  void remove(int v, int f) {
    auto& list = own(v);
    list.erase(std::remove(list.begin(), list.end(), f), list.end());
  }

 private:
  std::vector<int>& own(int v) {
    const auto it = changed_.find(v);
    if (it != changed_.end()) return it->second;
    const std::span<const int> base = faces_of(v);
    return changed_.emplace(v, std::vector<int>(base.begin(), base.end())).first->second;
  }

  std::vector<int> start_, faces_;  // as built
  std::unordered_map<int, std::vector<int>> changed_;
  int num_vertices_ = 0;
};

// Index of v in face f, or -1.
int corner_of(const std::array<int, 3>& face, int v) {
  for (int k = 0; k < 3; ++k)
    if (face[k] == v) return k;
  return -1;
}

// Faces holding the directed edge a->b and b->a (either may be -1).
std::array<int, 2> edge_faces(const TriMesh& mesh, const FaceIncidence& inc, int a, int b) {
  std::array<int, 2> out = {-1, -1};
  for (int f : inc.faces_of(a)) {
    const auto& t = mesh.faces[f];
    const int k = corner_of(t, a);
    if (t[(k + 1) % 3] == b) out[0] = f;
    if (t[(k + 2) % 3] == b) out[1] = f;
  }
  return out;
}

// Splits edge (a, b) at (1 - t) a + t b. Face (a, b, c) becomes (a, m, c) in place plus (m, b, c);
// face (b, a, d), when the edge is interior, becomes (b, m, d) in place plus (m, a, d).
void split_edge(TriMesh& mesh, FaceIncidence& inc, int a, int b, double t = 0.5) {
  const auto [f1, f2] = edge_faces(mesh, inc, a, b);
  if (f1 < 0 && f2 < 0) throw SolverError("conformal", "internal: split of a missing edge requested");
  const int m = mesh.num_vertices();
  mesh.positions.push_back((1.0 - t) * mesh.positions[a] + t * mesh.positions[b]);
  inc.add_vertex();
  auto split_face = [&](int f, int from, int to) {
    auto& tri = mesh.faces[f];
    const int k = corner_of(tri, from);
    const int c = tri[(k + 2) % 3];
    tri = {from, m, c};
    const int g = mesh.num_faces();
    mesh.faces.push_back({m, to, c});
    inc.remove(to, f);
    inc.add(to, g);
    inc.add(c, g);
    inc.add(m, f);
    inc.add(m, g);
  };
  if (f1 >= 0) split_face(f1, a, b);
  if (f2 >= 0) split_face(f2, b, a);
}

}  // namespace

RefineResult split_ears_and_chords(TriMesh& mesh, DiskSides& sides) {
  RefineResult result;
  FaceIncidence inc(mesh);

  // Ears first: the split edge of an ear is itself a chord, counted as an ear.
  for (int v : sides.loop) {
    if (sides.is_corner(v) || inc.faces_of(v).size() != 1) continue;
    const auto& t = mesh.faces[inc.faces_of(v)[0]];
    const int k = corner_of(t, v);
    const int a = t[(k + 1) % 3], b = t[(k + 2) % 3];
    if (const auto ef = edge_faces(mesh, inc, a, b); ef[0] < 0 || ef[1] < 0)
      throw InputError("too-small", "the mesh is a single triangle at boundary vertex " + std::to_string(v));
    split_edge(mesh, inc, a, b);
    result.added_vertex_parents.push_back({a, b});
    extend_roles(sides, mesh.num_vertices());
    ++result.split_ears;
  }

  // Chords: interior edges between two vertices of one side. Splits only add interior vertices, so
  // one scan over the boundary vertices' edges finds them all.
  for (int a : sides.loop) {
    std::vector<int> neighbours;
    for (int f : inc.faces_of(a)) {
      const auto& t = mesh.faces[f];
      const int k = corner_of(t, a);
      neighbours.push_back(t[(k + 1) % 3]);
    }
    for (int b : neighbours) {
      if (b <= a || !sides.is_boundary(b) || !sides.share_side(a, b)) continue;
      const auto ef = edge_faces(mesh, inc, a, b);
      if (ef[0] < 0 || ef[1] < 0) continue;  // a boundary edge
      split_edge(mesh, inc, a, b);
      result.added_vertex_parents.push_back({a, b});
      extend_roles(sides, mesh.num_vertices());
      ++result.split_chords;
    }
  }
  return result;
}

}  // namespace otquad::conformal_detail

namespace otquad::conformal_detail {

std::vector<std::array<int, 2>> split_edges(TriMesh& mesh, const std::vector<EdgeSplit>& splits,
                                            std::vector<double>* weights) {
  FaceIncidence inc(mesh);
  std::vector<std::array<int, 2>> parents;
  for (const EdgeSplit& s : splits) {
    if (const auto ef = edge_faces(mesh, inc, s.a, s.b); ef[0] < 0 && ef[1] < 0) continue;  // already split
    split_edge(mesh, inc, s.a, s.b, s.t);
    parents.push_back({s.a, s.b});
    if (weights) weights->push_back(s.t);
  }
  return parents;
}

std::vector<EdgeSplit> flat_corner_splits(const TriMesh& mesh, const EdgeTopology& topology,
                                          const std::vector<std::array<int, 2>>& flat_corners,
                                          const std::vector<double>& lengths) {
  std::vector<EdgeSplit> splits;
  for (const auto& [f, k] : flat_corners) {
    const auto& t = mesh.faces[f];
    const auto& fe = topology.face_edges[f];
    const double l_ab = lengths[fe[k]], l_ca = lengths[fe[(k + 2) % 3]], l_bc = lengths[fe[(k + 1) % 3]];
    const double foot = (l_ab * l_ab + l_ca * l_ca - l_bc * l_bc) / (2 * l_ab * l_ab);
    splits.push_back({t[(k + 1) % 3], t[(k + 2) % 3], std::clamp(foot, 0.2, 0.8)});
  }
  return splits;
}

EdgeTopology refreshed_topology(const EdgeTopology& old, const std::vector<std::array<int, 3>>& old_faces,
                                const TriMesh& mesh) {
  const int m_old = static_cast<int>(old_faces.size()), m = mesh.num_faces();
  std::vector<int> changed;  // faces of `mesh` whose vertices differ from before (ascending)
  std::vector<char> is_changed(m, 0);
  for (int f = 0; f < m; ++f)
    if (f >= m_old || mesh.faces[f] != old_faces[f]) changed.push_back(f), is_changed[f] = 1;
  auto edge_of = [&](const std::array<int, 3>& t, int k) {
    const int a = t[(k + 1) % 3], b = t[(k + 2) % 3];
    return std::array<int, 2>{std::min(a, b), std::max(a, b)};
  };
  // The edges the changed faces had and have: only their face lists can differ.
  std::vector<std::array<int, 2>> touched;
  for (int f : changed) {
    for (int k = 0; k < 3; ++k) touched.push_back(edge_of(mesh.faces[f], k));
    if (f < m_old)
      for (int k = 0; k < 3; ++k) touched.push_back(edge_of(old_faces[f], k));
  }
  std::sort(touched.begin(), touched.end());
  touched.erase(std::unique(touched.begin(), touched.end()), touched.end());
  // Per touched edge, its faces now: the unchanged ones it had, and the changed faces holding it.
  std::vector<std::vector<int>> touched_faces(touched.size());
  auto touched_index = [&](const std::array<int, 2>& e) {
    return static_cast<int>(std::lower_bound(touched.begin(), touched.end(), e) - touched.begin());
  };
  for (size_t i = 0; i < touched.size(); ++i) {
    const auto it = std::lower_bound(old.edge_vertices.begin(), old.edge_vertices.end(), touched[i]);
    if (it == old.edge_vertices.end() || *it != touched[i]) continue;
    for (int f : old.edge_faces[it - old.edge_vertices.begin()])
      if (f >= 0 && !is_changed[f]) touched_faces[i].push_back(f);
  }
  for (int f : changed)
    for (int k = 0; k < 3; ++k) touched_faces[touched_index(edge_of(mesh.faces[f], k))].push_back(f);

  // Merge the old edges still in use with the new ones, both sorted by (a, b).
  EdgeTopology out;
  const int e_old = static_cast<int>(old.edge_vertices.size());
  std::vector<int> renumbered(e_old, -1);
  out.edge_vertices.reserve(e_old + touched.size());
  out.edge_faces.reserve(e_old + touched.size());
  auto emit_touched = [&](size_t i) {
    std::vector<int>& faces = touched_faces[i];
    if (faces.empty()) return -1;  // no longer an edge (a split edge)
    std::sort(faces.begin(), faces.end());
    out.edge_vertices.push_back(touched[i]);
    out.edge_faces.push_back({faces[0], faces.size() > 1 ? faces[1] : -1});
    return static_cast<int>(out.edge_vertices.size()) - 1;
  };
  size_t next_touched = 0;
  for (int e = 0; e < e_old; ++e) {
    const auto& ev = old.edge_vertices[e];
    while (next_touched < touched.size() && touched[next_touched] < ev) emit_touched(next_touched++);
    if (next_touched < touched.size() && touched[next_touched] == ev) {
      renumbered[e] = emit_touched(next_touched++);
    } else {
      renumbered[e] = static_cast<int>(out.edge_vertices.size());
      out.edge_vertices.push_back(ev);
      out.edge_faces.push_back(old.edge_faces[e]);
    }
  }
  while (next_touched < touched.size()) emit_touched(next_touched++);

  out.face_edges.resize(m);
  for (int f = 0; f < m; ++f) {
    if (!is_changed[f]) {
      for (int k = 0; k < 3; ++k) out.face_edges[f][k] = renumbered[old.face_edges[f][k]];
      continue;
    }
    for (int k = 0; k < 3; ++k) {
      const auto e = edge_of(mesh.faces[f], k);
      out.face_edges[f][k] =
          static_cast<int>(std::lower_bound(out.edge_vertices.begin(), out.edge_vertices.end(), e) -
                           out.edge_vertices.begin());
    }
  }
  return out;
}

}  // namespace otquad::conformal_detail
