#include <doctest/doctest.h>

#include "codec/spec_json.h"

using namespace otquad;

namespace {
bool has_error_at(const codec::SpecParse& parsed, const std::string& pointer) {
  for (const auto& e : parsed.errors)
    if (e.pointer == pointer) return true;
  return false;
}
}  // namespace

TEST_CASE("parse_spec: empty object gives the documented defaults") {
  const auto parsed = codec::parse_spec(std::string("{}"));
  REQUIRE(parsed.spec.has_value());
  CHECK(parsed.spec->density.base == 1.0);
  CHECK(parsed.spec->quads.target_count == 4000);
  CHECK(parsed.spec->solver.tolerance == 1e-3);
  CHECK(parsed.spec->solver.max_iterations == 200);
  CHECK(parsed.spec->domain_scale == 1.1);
  CHECK_FALSE(parsed.spec->corners.has_value());
  CHECK(parsed.spec->layout == Layout::rectangle);
}

TEST_CASE("parse_spec: layout names map to the pipeline's layouts; the O-grid refuses rectangle-only keys") {
  CHECK(codec::parse_spec(std::string(R"({"layout": "ogrid"})")).spec->layout == Layout::ogrid);
  CHECK(codec::parse_spec(std::string(R"({"layout": "auto"})")).spec->layout == Layout::automatic);
  CHECK(codec::parse_spec(std::string(R"({"layout": "rectangle"})")).spec->layout == Layout::rectangle);
  CHECK(has_error_at(codec::parse_spec(std::string(R"({"layout": "disk"})")), "/layout"));
  CHECK(has_error_at(codec::parse_spec(std::string(R"({"layout": "ogrid", "corners": [1, 2, 3, 4]})")), "/corners"));
  CHECK(has_error_at(codec::parse_spec(std::string(R"({"layout": "ogrid", "quads": {"resolution": [4, 4]}})")),
                     "/quads/resolution"));
  CHECK(codec::parse_spec(std::string(R"({})")).spec->quads.smoothing);
  CHECK_FALSE(codec::parse_spec(std::string(R"({"quads": {"smoothing": false}})")).spec->quads.smoothing);
  CHECK(has_error_at(codec::parse_spec(std::string(R"({"quads": {"smoothing": 1}})")), "/quads/smoothing"));
  CHECK(codec::parse_spec(std::string(R"({})")).spec->quads.max_area_change == 0.25);
  CHECK(codec::parse_spec(std::string(R"({"quads": {"max_area_change": 0.5}})")).spec->quads.max_area_change == 0.5);
  for (const char* bad : {R"({"quads": {"max_area_change": 0}})", R"({"quads": {"max_area_change": 0.95}})",
                          R"({"quads": {"max_area_change": "0.3"}})"})
    CHECK(has_error_at(codec::parse_spec(std::string(bad)), "/quads/max_area_change"));
  // With auto, corners simply pin the rectangle.
  CHECK(codec::parse_spec(std::string(R"({"layout": "auto", "corners": [1, 2, 3, 4]})")).spec.has_value());
}

TEST_CASE("parse_spec: a full spec is read member by member") {
  const auto parsed = codec::parse_spec(std::string(R"({
    "density": {"base": 0.5, "bumps": [{"center": [1, 2, 3], "sigma": 2, "amplitude": 4},
                                        {"vertex": 7, "sigma": 1, "amplitude": -0.2}],
                "vertex_scale": [1, 2, 3]},
    "corners": [4, 3, 2, 1],
    "quads": {"resolution": [30, 20]},
    "solver": {"tolerance": 1e-6, "max_iterations": 50, "domain_scale": 1.2}})"));
  REQUIRE(parsed.spec.has_value());
  const auto& s = *parsed.spec;
  CHECK(s.density.base == 0.5);
  REQUIRE(s.density.bumps.size() == 2);
  CHECK(s.density.bumps[0].center->z() == 3);
  CHECK(*s.density.bumps[1].vertex == 7);
  CHECK(s.density.bumps[1].amplitude == -0.2);
  CHECK(s.density.vertex_scale.size() == 3);
  CHECK((*s.corners)[0] == 4);
  CHECK((*s.quads.resolution)[1] == 20);
  CHECK(s.solver.tolerance == 1e-6);
  CHECK(s.solver.max_iterations == 50);
  CHECK(s.domain_scale == 1.2);
}

TEST_CASE("parse_spec: malformed JSON is flagged as such") {
  const auto parsed = codec::parse_spec(std::string("{\"density\": "));
  CHECK(parsed.malformed_json);
  CHECK_FALSE(parsed.spec.has_value());
}

TEST_CASE("parse_spec: schema violations are located by JSON pointer") {
  CHECK(has_error_at(codec::parse_spec(std::string(R"({"density": {"bumps": [{"center": [0,0,0], "sigma": -1, "amplitude": 1}]}})")),
                     "/density/bumps/0/sigma"));
  CHECK(has_error_at(codec::parse_spec(std::string(R"({"density": {"base": "1"}})")), "/density/base"));
  CHECK(has_error_at(codec::parse_spec(std::string(R"({"quads": {"target_count": 2.5}})")), "/quads/target_count"));
  CHECK(has_error_at(codec::parse_spec(std::string(R"({"density": {"vertex_scale": [1, 0]}})")), "/density/vertex_scale/1"));
  CHECK(has_error_at(codec::parse_spec(std::string(R"({"corners": [1, 2, 3]})")), "/corners"));
  const auto unknown = codec::parse_spec(std::string(R"({"densty": {}})"));
  CHECK_FALSE(unknown.spec.has_value());
  CHECK_FALSE(unknown.errors.empty());
  const auto infinite = codec::parse_spec(std::string(R"({"density": {"base": 1e999}})"));
  CHECK_FALSE(infinite.spec.has_value());
}

TEST_CASE("check_spec_against_mesh: ids out of range and rho <= 0 need the mesh") {
  PolygonSoup soup;
  for (int i = 0; i < 4; ++i) soup.positions.emplace_back(i, 0, 0);
  auto parsed = codec::parse_spec(std::string(R"({"density": {"bumps": [{"vertex": 9, "sigma": 1, "amplitude": 1}]}, "corners": [0, 1, 2, 8]})"));
  REQUIRE(parsed.spec.has_value());
  const auto errors = codec::check_spec_against_mesh(*parsed.spec, soup);
  CHECK(errors.size() == 2);
  CHECK(codec::describe(errors).find("/density/bumps/0/vertex") != std::string::npos);
  CHECK(codec::describe(errors).find("/corners/3") != std::string::npos);
}

TEST_CASE("parse_spec: solver.ot_points takes a count, \"all\" or \"auto\" (the default)") {
  CHECK(codec::parse_spec(std::string("{}")).spec->ot_points.mode == OtPoints::Mode::automatic);
  CHECK(codec::parse_spec(std::string(R"({"solver": {"ot_points": "auto"}})")).spec->ot_points.mode ==
        OtPoints::Mode::automatic);
  CHECK(codec::parse_spec(std::string(R"({"solver": {"ot_points": "all"}})")).spec->ot_points.mode ==
        OtPoints::Mode::all);
  const auto count = codec::parse_spec(std::string(R"({"solver": {"ot_points": 32000}})"));
  REQUIRE(count.spec.has_value());
  CHECK(count.spec->ot_points.mode == OtPoints::Mode::count);
  CHECK(count.spec->ot_points.count == 32000);
  for (const char* bad : {R"({"solver": {"ot_points": 0}})", R"({"solver": {"ot_points": -5}})",
                          R"({"solver": {"ot_points": 2.5}})", R"({"solver": {"ot_points": "half"}})",
                          R"({"solver": {"ot_points": 1e12}})", R"({"solver": {"ot_points": null}})"}) {
    CAPTURE(bad);
    const auto parsed = codec::parse_spec(std::string(bad));
    CHECK_FALSE(parsed.spec.has_value());
    CHECK(has_error_at(parsed, "/solver/ot_points"));
  }
  // Centroids need every vertex's cell.
  CHECK(has_error_at(codec::parse_spec(std::string(R"({"solver": {"ot_points": 1000, "placement": "centroid"}})")),
                     "/solver/ot_points"));
  CHECK(codec::parse_spec(std::string(R"({"solver": {"ot_points": "all", "placement": "centroid"}})")).spec.has_value());
}
