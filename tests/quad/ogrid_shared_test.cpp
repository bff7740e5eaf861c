#include <doctest/doctest.h>

#include <cstdio>
#include <filesystem>

#include "core/conformal/disk_map.h"
#include "core/mesh/mesh_io.h"
#include "core/mesh/validate.h"
#include "core/quad/ogrid.h"
#include "core/quad/ogrid_pullback.h"
#include "tests/quad/ogrid_pullback_checks.h"
#include "tests/support/test_data.h"

using namespace otquad;

// What the O-grid layout alone gives through the plain disk map (no OT): the pull-back's promises
// hold on every shared disk mesh; the quality is printed for comparison with the rectangle.
TEST_CASE("pull_back_ogrid: every shared disk mesh through its disk map") {
  const auto data = testing::shared_data_or_skip("ogrid shared meshes");
  if (!data) return;
  for (const auto& path : testing::shared_disk_meshes(*data, false)) {
    CAPTURE(path);
    const DiskMap map = map_to_disk(to_tri_mesh(read_polygon_soup(path)));
    for (int target : {1000, 4000}) {
      const auto [n, m] = ogrid_resolution(target);
      const OGridTemplate g = make_ogrid(n, m);
      PullbackStats stats;
      const QuadMesh q = pull_back_ogrid(map.mesh, map.uv, map.boundary, g, 1.0, &stats);
      // Orientation against the surface normals: 99 %. Where the disk map shrinks a strongly curved
      // region (aphrodite, human_brain), a quad spans a fold and disagrees with a triangle under
      // one of its nodes (measured: up to 7 of 972).
      const QuadQuality quality = testing::check_ogrid_pullback(map.mesh, map.uv, map.boundary, g, q, 1.0, 0.99);
      std::printf("ogrid %-26s n=%3d m=%3d: sj min %.3f p01 %.3f, non-positive %ld, angles %.1f..%.1f, edge ratio "
                  "max %.2f, %d nodes outside\n",
                  std::filesystem::path(path).filename().string().c_str(), n, m, quality.scaled_jacobian.min,
                  quality.scaled_jacobian.p01, quality.non_positive_jacobian, quality.min_angle_deg.min,
                  quality.max_angle_deg.max, quality.edge_ratio.max, stats.nodes_outside);
    }
  }
}
