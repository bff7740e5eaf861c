#include "codec/spec_json.h"

#include <algorithm>
#include <mutex>
#include <string_view>

#include <valijson/adapters/nlohmann_json_adapter.hpp>
#include <valijson/schema.hpp>
#include <valijson/schema_parser.hpp>
#include <valijson/validation_results.hpp>
#include <valijson/validator.hpp>

#include "codec/embedded_schemas.h"
#include "core/mesh/validate.h"

namespace otquad::codec {
namespace {

using nlohmann::json;

// The compiled schema, parsed once; valijson schemas are immutable after population.
const valijson::Schema& density_spec_schema() {
  static valijson::Schema schema;  // not copyable: populated in place, once
  static std::once_flag once;
  std::call_once(once, [] {
    const json document = json::parse(k_density_spec_schema);
    valijson::SchemaParser parser;
    valijson::adapters::NlohmannJsonAdapter adapter(document);
    parser.populateSchema(adapter, schema);
  });
  return schema;
}

// valijson's context ("<root>", "[density]", "[bumps]", "[0]") as a JSON pointer.
std::string to_pointer(const std::vector<std::string>& context) {
  std::string pointer;
  for (const auto& part : context) {
    if (part == "<root>") continue;
    std::string_view token = part;
    if (token.size() >= 2 && token.front() == '[' && token.back() == ']') token = token.substr(1, token.size() - 2);
    if (token.size() >= 2 && token.front() == '"' && token.back() == '"') token = token.substr(1, token.size() - 2);
    pointer.push_back('/');
    pointer.append(token);
  }
  return pointer;
}

// valijson reports every enclosing schema as failing too; keep only the innermost errors.
SpecErrors innermost(std::vector<FieldError> all) {
  SpecErrors kept;
  for (const auto& e : all) {
    const bool has_deeper = std::any_of(all.begin(), all.end(), [&](const FieldError& other) {
      return other.pointer.size() > e.pointer.size() && other.pointer.compare(0, e.pointer.size(), e.pointer) == 0 &&
             other.pointer[e.pointer.size()] == '/';
    });
    const bool wrapper = e.message.rfind("Failed to validate against schema associated with", 0) == 0 ||
                         e.message.rfind("Failed to validate item", 0) == 0;
    if ((has_deeper || wrapper) && all.size() > 1) continue;
    if (std::none_of(kept.begin(), kept.end(), [&](const FieldError& k) { return k.pointer == e.pointer && k.message == e.message; }))
      kept.push_back(e);
  }
  return kept;
}

SpecErrors schema_errors(const json& document) {
  valijson::Validator validator;  // strict types: "3" is not a number
  valijson::ValidationResults results;
  valijson::adapters::NlohmannJsonAdapter target(document);
  if (validator.validate(density_spec_schema(), target, &results)) return {};
  std::vector<FieldError> all;
  for (const auto& e : results) all.push_back({to_pointer(e.context), e.description});
  return innermost(std::move(all));
}

PipelineSpec to_spec(const json& d) {
  PipelineSpec spec;
  if (d.contains("density")) {
    const json& den = d["density"];
    spec.density.base = den.value("base", 1.0);
    if (den.contains("bumps"))
      for (const json& b : den["bumps"]) {
        GaussianBump bump;
        if (b.contains("center")) bump.center = Eigen::Vector3d(b["center"][0], b["center"][1], b["center"][2]);
        if (b.contains("vertex")) bump.vertex = b["vertex"].get<int>();
        bump.sigma = b["sigma"];
        bump.amplitude = b["amplitude"];
        spec.density.bumps.push_back(bump);
      }
    if (den.contains("vertex_scale")) spec.density.vertex_scale = den["vertex_scale"].get<std::vector<double>>();
  }
  if (d.contains("layout")) {
    const std::string layout = d["layout"];
    spec.layout = layout == "ogrid" ? Layout::ogrid : layout == "auto" ? Layout::automatic : Layout::rectangle;
  }
  if (d.contains("corners")) {
    const auto c = d["corners"].get<std::vector<int>>();
    spec.corners = std::array<int, 4>{c[0], c[1], c[2], c[3]};
  }
  if (d.contains("quads")) {
    const json& q = d["quads"];
    if (q.contains("target_count")) spec.quads.target_count = q["target_count"];
    if (q.contains("resolution")) spec.quads.resolution = std::array<int, 2>{q["resolution"][0], q["resolution"][1]};
    spec.quads.smoothing = q.value("smoothing", spec.quads.smoothing);
    spec.quads.max_area_change = q.value("max_area_change", spec.quads.max_area_change);
  }
  if (d.contains("solver")) {
    const json& s = d["solver"];
    spec.solver.tolerance = s.value("tolerance", spec.solver.tolerance);
    spec.solver.max_iterations = s.value("max_iterations", spec.solver.max_iterations);
    spec.domain_scale = s.value("domain_scale", spec.domain_scale);
    if (s.value("placement", std::string("brenier")) == "centroid") spec.placement = VertexPlacement::centroid;
    if (s.contains("ot_points")) {
      if (s["ot_points"].is_string())
        spec.ot_points.mode = s["ot_points"] == "auto" ? OtPoints::Mode::automatic : OtPoints::Mode::all;
      else
        spec.ot_points = {OtPoints::Mode::count, s["ot_points"].get<int>()};
    }
  }
  return spec;
}

}  // namespace

SpecParse parse_spec(const std::string& json_text) {
  json document;
  try {
    document = json::parse(json_text);
  } catch (const json::exception& e) {  // parse_error, and out_of_range for numbers like 1e999
    SpecParse result;
    result.malformed_json = true;
    result.errors.push_back({"", std::string("malformed JSON: ") + e.what()});
    return result;
  }
  return parse_spec(document);
}

SpecParse parse_spec(const json& document) {
  SpecParse result;
  result.errors = schema_errors(document);
  if (!result.errors.empty()) return result;
  PipelineSpec spec = to_spec(document);
  // Finite-value rules that JSON Schema cannot express (e.g. 1e999 parses as infinity).
  result.errors = check_density_values(spec.density);
  // The O-grid has neither corners nor an nx x ny grid.
  if (spec.layout == Layout::ogrid && spec.corners)
    result.errors.push_back({"/corners", "corners apply only to the rectangle layout, not to layout \"ogrid\""});
  if (spec.layout == Layout::ogrid && spec.quads.resolution)
    result.errors.push_back({"/quads/resolution", "an [nx, ny] grid applies only to the rectangle layout; use "
                                                  "quads.target_count with layout \"ogrid\""});
  if (spec.ot_points.mode == OtPoints::Mode::count && spec.placement == VertexPlacement::centroid)
    result.errors.push_back({"/solver/ot_points", "a coarse OT needs placement \"brenier\" (centroids need every "
                                                  "vertex's cell); use \"all\""});
  if (!result.errors.empty()) return result;
  result.spec = std::move(spec);
  return result;
}

SpecErrors check_spec_against_mesh(const PipelineSpec& spec, const PolygonSoup& soup) {
  SpecErrors errors = check_density_field(spec.density, soup.positions);
  if (spec.corners)
    for (int k = 0; k < 4; ++k)
      if ((*spec.corners)[k] >= soup.num_vertices())
        errors.push_back({"/corners/" + std::to_string(k), "vertex id " + std::to_string((*spec.corners)[k]) +
                                                              " is out of range (the mesh has " +
                                                              std::to_string(soup.num_vertices()) + " vertices)"});
  return errors;
}

std::string describe(const SpecErrors& errors) {
  std::string out;
  for (const auto& e : errors) {
    if (!out.empty()) out += "; ";
    out += (e.pointer.empty() ? std::string("(document)") : e.pointer) + ": " + e.message;
  }
  return out;
}

}  // namespace otquad::codec
