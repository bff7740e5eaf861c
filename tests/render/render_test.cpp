#include <cmath>
#include <string>
#include <vector>

#include <doctest/doctest.h>

#include "core/common/errors.h"
#include "render/svg.h"
#include "tests/support/procedural_meshes.h"

using namespace otquad;
using namespace otquad::testing;

namespace {

size_t count(const std::string& text, const std::string& what) {
  size_t n = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + what.size())) ++n;
  return n;
}

// Tags balance (a stack of open elements), attribute quotes close, one root <svg> element.
bool well_formed(const std::string& svg) {
  std::vector<std::string> open;
  int roots = 0;
  for (size_t at = svg.find('<'); at != std::string::npos; at = svg.find('<', at + 1)) {
    const size_t end = svg.find('>', at);
    if (end == std::string::npos) return false;
    std::string tag = svg.substr(at + 1, end - at - 1);
    if (count(tag, "\"") % 2 != 0) return false;
    if (tag.empty()) return false;
    if (tag[0] == '/') {
      if (open.empty() || open.back() != tag.substr(1)) return false;
      open.pop_back();
    } else if (tag.back() != '/') {
      const std::string name = tag.substr(0, tag.find_first_of(" \n"));
      if (open.empty()) ++roots;
      open.push_back(name);
    } else if (open.empty()) {
      return false;
    }
    at = end;
  }
  return open.empty() && roots == 1;
}

struct DomainCase {
  TriMesh mesh;
  std::vector<Eigen::Vector2d> uv;
  std::vector<double> rho;
  Box2 domain;
  QuadMesh quads;
};

DomainCase domain_case(int n, double width, int quad_nx, int quad_ny) {
  DomainCase c;
  c.mesh = grid_mesh(n, n, width, 1.0);
  c.domain = {{0, 0}, {width, 1.0}};
  for (const auto& p : c.mesh.positions) {
    c.uv.emplace_back(p.x(), p.y());
    c.rho.push_back(1 + 50 * std::exp(-10 * ((p.x() - 0.5) * (p.x() - 0.5) + (p.y() - 0.5) * (p.y() - 0.5))));
  }
  std::array<std::vector<int>, 4> sides;
  auto id = [n](int i, int j) { return j * (n + 1) + i; };
  for (int i = 0; i <= n; ++i) sides[0].push_back(id(i, 0));
  for (int j = 0; j <= n; ++j) sides[1].push_back(id(n, j));
  for (int i = n; i >= 0; --i) sides[2].push_back(id(i, n));
  for (int j = n; j >= 0; --j) sides[3].push_back(id(0, j));
  c.quads = pull_back_grid(c.mesh, c.uv, c.domain, sides, quad_nx, quad_ny);
  return c;
}

bool starts_and_ends_as_svg(const std::string& svg) {
  return svg.rfind("<svg", 0) == 0 && svg.size() > 7 && svg.compare(svg.size() - 7, 7, "</svg>\n") == 0;
}

}  // namespace

TEST_CASE("domain_svg: one polygon per triangle, the grid as one path, a legend") {
  const DomainCase c = domain_case(12, 2.0, 20, 10);
  const std::string svg = domain_svg(c.domain, c.quads, c.uv, c.mesh.faces, c.rho);
  CHECK(starts_and_ends_as_svg(svg));
  CHECK(well_formed(svg));
  CHECK(count(svg, "<polygon") == c.mesh.faces.size());
  CHECK(count(svg, "class=\"quad-grid\"") == 1);
  // An exact regular grid: each of the (nx + 1) + (ny + 1) lines is one straight segment.
  const size_t d = svg.find("d=\"", svg.find("class=\"quad-grid\""));
  const std::string path = svg.substr(d + 3, svg.find('"', d + 3) - d - 3);
  CHECK(count(path, "M") == 21u + 11u);
  CHECK(count(path, "L") == 21u + 11u);
  CHECK(count(svg, "id=\"legend\"") == 1);
  CHECK(svg.find("rho (log)") != std::string::npos);  // rho spans 1 .. 51
  CHECK(svg.find("max 51<") != std::string::npos);
  CHECK(svg.find("min 1<") != std::string::npos);
}

TEST_CASE("domain_svg: above the polygon limit the density becomes a compact raster") {
  const DomainCase c = domain_case(160, 1.0, 100, 100);
  REQUIRE(int(c.mesh.faces.size()) > kSvgMaxTrianglePolygons);
  const std::string svg = domain_svg(c.domain, c.quads, c.uv, c.mesh.faces, c.rho);
  CHECK(starts_and_ends_as_svg(svg));
  CHECK(well_formed(svg));
  CHECK(count(svg, "<polygon") == 0);
  CHECK(count(svg, "<rect") > 200);
  CHECK(svg.size() < 3'000'000);
}

TEST_CASE("domain_svg: constant density, no quads, and mismatched inputs") {
  DomainCase c = domain_case(4, 1.0, 2, 2);
  std::fill(c.rho.begin(), c.rho.end(), 2.0);
  const std::string svg = domain_svg(c.domain, QuadMesh{}, c.uv, c.mesh.faces, c.rho);
  CHECK(well_formed(svg));
  CHECK(count(svg, "quad-grid") == 0);
  CHECK(count(svg, "<polygon") == c.mesh.faces.size());
  c.rho.pop_back();
  CHECK_THROWS_AS(domain_svg(c.domain, c.quads, c.uv, c.mesh.faces, c.rho), InputError);
}

TEST_CASE("convergence_svg: three series, one marker per iteration, axes") {
  std::vector<OtIteration> trace;
  double error = 3.0;
  for (int k = 1; k <= 7; ++k) {
    error = k < 4 ? error * 0.5 : error * error * 0.1;
    OtIteration t;
    t.iteration = k;
    t.max_rel_error = error;
    t.l1_rel_error = error / 7;
    t.step = k < 3 ? 0.25 : 1.0;
    t.halvings = k < 3 ? 2 : 0;
    trace.push_back(t);
  }
  trace.back().l1_rel_error = 0;  // exact: drawn at the axis floor, not lost
  const std::string svg = convergence_svg(trace);
  CHECK(starts_and_ends_as_svg(svg));
  CHECK(well_formed(svg));
  CHECK(count(svg, "class=\"series ") == 3);
  CHECK(count(svg, "<circle") == trace.size());
  CHECK(count(svg, "class=\"axes\"") == 1);
  CHECK(svg.find("Newton iteration") != std::string::npos);
  CHECK(svg.find("nan") == std::string::npos);

  const std::string empty = convergence_svg({});
  CHECK(starts_and_ends_as_svg(empty));
  CHECK(well_formed(empty));
  CHECK(count(empty, "series") == 0);
}
