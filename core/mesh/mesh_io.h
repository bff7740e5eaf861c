#pragma once
// Mesh input through OpenMesh's readers (OBJ, OFF, PLY ascii/binary, STL ascii/binary), any of them
// gzip-compressed (".obj.gz"), and the OBJ writer for parameterised triangle meshes.
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/mesh/tri_mesh.h"

namespace otquad {

// True when the file name ends in a supported extension (optionally followed by ".gz").
bool is_supported_mesh_file(const std::string& filename);

// Reads a mesh file as written: polygons kept (so validation can report non-triangles), no vertex
// merged or dropped. Throws InputError with code "unsupported-format" for an unknown extension and
// "parse-error" (message names the file and, where known, the line) for unreadable content.
PolygonSoup read_polygon_soup(const std::string& path);

// The same from bytes in memory; `filename` only selects the format by its extension.
PolygonSoup read_polygon_soup_from_memory(const std::string& bytes, const std::string& filename);

// Writes `mesh` as OBJ with one `vt` per vertex (in vertex order) and faces `f a/a b/b c/c`.
void write_obj_with_uv(const std::string& path, const TriMesh& mesh,
                       const std::vector<Eigen::Vector2d>& uv);

}  // namespace otquad
