#include "codec/report_json.h"

namespace otquad::codec {

using nlohmann::json;

json to_json(const Summary& s) {
  return {{"count", s.count}, {"mean", s.mean}, {"std", s.std}, {"min", s.min}, {"max", s.max},
          {"p01", s.p01},     {"p05", s.p05},   {"p50", s.p50}, {"p95", s.p95}, {"p99", s.p99}};
}

json to_json(const NewtonStep& step) {
  return {{"round", step.round},
          {"max_error", step.max_error},
          {"step", step.step},
          {"capped", step.capped},
          {"trials", step.trials},
          {"pcg_iterations", step.pcg_iterations},
          {"refactorized", step.refactorized},
          {"flat_faces", step.flat_faces},
          {"degenerate_faces", step.degenerate_faces},
          {"seconds", step.seconds}};
}

json to_json(const ConformalReport& r) {
  json newton = json::array();
  for (const NewtonStep& step : r.newton_trace) newton.push_back(to_json(step));
  return {{"path", r.path},
          {"fallback_reason", r.fallback_reason},
          {"corner_method", r.corner_method},
          {"corners", r.corners},
          {"corner_angles_deg", r.corner_angles_deg},
          {"corner_scale", r.corner_scale},
          {"width", r.width},
          {"height", r.height},
          {"modulus", r.modulus},
          {"iterations", r.iterations},
          {"max_angle_error", r.max_angle_error},
          {"quasi_conformal", to_json(r.quasi_conformal)},
          {"log_area_ratio", to_json(r.log_area_ratio)},
          {"log_scale_spread", r.log_scale_spread},
          {"split_ears", r.split_ears},
          {"split_chords", r.split_chords},
          {"split_flat", r.split_flat},
          {"inverted_triangles", r.inverted_triangles},
          {"factorizations", r.factorizations},
          {"newton", newton},
          {"seconds_corners", r.seconds_corners},
          {"seconds_newton", r.seconds_newton},
          {"seconds_layout", r.seconds_layout},
          {"seconds", r.seconds}};
}

json to_json(const DiskMapReport& r) {
  return {{"path", r.path},
          {"fallback_reason", r.fallback_reason},
          {"iterations", r.iterations},
          {"curvature_rounds", r.curvature_rounds},
          {"curvature_change", r.curvature_change},
          {"max_angle_error", r.max_angle_error},
          {"mobius_shift", r.mobius_shift},
          {"centre_offset", r.centre_offset},
          {"quasi_conformal", to_json(r.quasi_conformal)},
          {"log_area_ratio", to_json(r.log_area_ratio)},
          {"log_scale_spread", r.log_scale_spread},
          {"split_ears", r.split_ears},
          {"split_flat", r.split_flat},
          {"inverted_triangles", r.inverted_triangles},
          {"seconds", r.seconds}};
}

json to_json(const OtIteration& it) {
  return {{"iteration", it.iteration},
          {"max_rel_error", it.max_rel_error},
          {"l1_rel_error", it.l1_rel_error},
          {"step", it.step},
          {"halvings", it.halvings},
          {"min_cell_over_target", it.min_cell_over_target},
          {"empty_cells", it.empty_cells},
          {"seconds", it.seconds}};
}

json to_json(const OtResult& result, const OtProblem& problem, const OtOptions& options) {
  json iterations = json::array();
  for (const OtIteration& it : result.trace) iterations.push_back(to_json(it));
  json levels = json::array();
  for (const OtLevel& level : result.levels)
    levels.push_back({{"points", level.points},
                      {"iterations", level.iterations},
                      {"evaluations", level.evaluations},
                      {"initial_max_rel_error", level.initial_max_rel_error},
                      {"max_rel_error", level.max_rel_error},
                      {"blend", level.blend},
                      {"converged", level.converged},
                      {"seconds", level.seconds}});
  return {{"points", problem.points.size()},
          {"tolerance", options.tolerance},
          {"converged", result.converged},
          {"stalled", result.stalled},
          {"initial_max_rel_error", result.initial_max_rel_error},
          {"evaluations", result.evaluations},
          {"analyses", result.analyses},
          {"triangulation_rebuilds", result.triangulation_rebuilds},
          {"seconds", result.seconds},
          {"triangulation_seconds", result.triangulation_seconds},
          {"integration_seconds", result.integration_seconds},
          {"factorization_seconds", result.factorization_seconds},
          {"levels", std::move(levels)},
          {"iterations", std::move(iterations)}};
}

json to_json(const QuadDefect& d) {
  json out = {{"quad", d.quad},
              {"scaled_jacobian", d.shape.scaled_jacobian},
              {"min_angle_deg", d.shape.min_angle_deg},
              {"max_angle_deg", d.shape.max_angle_deg},
              {"edge_ratio", d.shape.edge_ratio},
              {"warp_deg", d.shape.warp_deg},
              {"centre", {d.centre.x(), d.centre.y(), d.centre.z()}},
              {"fails", d.fails}};
  if (d.has_param) out["param_centre"] = {d.param_centre.x(), d.param_centre.y()};
  return out;
}

json to_json(const QuadQuality& q) {
  json worst = json::array();
  for (const QuadDefect& d : q.worst) worst.push_back(to_json(d));
  return {{"scaled_jacobian", to_json(q.scaled_jacobian)},
          {"non_positive_jacobian", q.non_positive_jacobian},
          {"min_angle_deg", to_json(q.min_angle_deg)},
          {"max_angle_deg", to_json(q.max_angle_deg)},
          {"edge_ratio", to_json(q.edge_ratio)},
          {"warp_deg", to_json(q.warp_deg)},
          {"worst_quad", q.worst_quad},
          {"gates",
           {{"scaled_jacobian_min", kGateScaledJacobian},
            {"angle_min_deg", kGateMinAngleDeg},
            {"angle_max_deg", kGateMaxAngleDeg},
            {"below_sj_0_3", q.below_sj_0_3},
            {"angle_outside_30_150", q.angle_outside_30_150},
            {"angle_below_30", q.angle_below_30},
            {"angle_above_150", q.angle_above_150},
            {"failing_any", q.failing_any_gate}}},
          {"worst", std::move(worst)}};
}

json to_json(const QuadGateSummary& g) {
  return {{"min_scaled_jacobian", g.min_scaled_jacobian},
          {"min_angle_deg", g.min_angle_deg},
          {"max_angle_deg", g.max_angle_deg},
          {"non_positive_jacobian", g.non_positive_jacobian},
          {"below_sj_0_3", g.below_sj_0_3},
          {"angle_outside_30_150", g.angle_outside_30_150},
          {"failing_any", g.failing_any}};
}

json to_json(const QuadSmoothingReport& r) {
  return {{"before", to_json(r.before)},
          {"after", to_json(r.after)},
          {"rounds", r.rounds},
          {"nodes_moved", r.nodes_moved},
          {"node_moves", r.node_moves},
          {"max_area_change", r.max_area_change},
          {"max_param_shift", r.max_param_shift},
          {"nodes_off_surface", r.nodes_off_surface},
          {"seconds", r.seconds}};
}

json to_json(const PipelineReport& r) {
  const auto& t = r.seconds;
  json out = {
      {"input", {{"vertices", r.input_vertices}, {"faces", r.input_faces}}},
      {"seconds",
       {{"load", t.load}, {"check", t.check}, {"conformal", t.conformal}, {"density", t.density},
        {"ot", t.ot}, {"quads", t.quads}, {"write", t.write}, {"total", t.total}}},
      {"layout", r.layout},
      {"layout_reason", r.layout_reason},
      {"conformal", r.disk_conformal ? to_json(*r.disk_conformal) : to_json(r.conformal)},
      {"domain", {{"x0", r.domain.lo.x()}, {"y0", r.domain.lo.y()}, {"x1", r.domain.hi.x()}, {"y1", r.domain.hi.y()}}},
      {"ot",
       {{"converged", r.ot_converged}, {"iterations", r.ot_iterations}, {"evaluations", r.ot_evaluations},
        {"final_max_rel_error", r.ot_final_max_rel_error}, {"points", r.ot_points},
        {"resolution", r.ot_resolution}}},
      {"density", {{"rho_min", r.rho_min}, {"rho_max", r.rho_max}}},
      {"area_fidelity", {{"conformal", to_json(r.area_fidelity.conformal)}, {"after_ot", to_json(r.area_fidelity.after_ot)}}},
      {"placement", r.placement},
      {"inverted_triangles", {{"before_repair", r.inverted_before_repair}, {"after_repair", r.inverted_after_repair},
                              {"reembedded_vertices", r.reembedded_vertices}, {"reembed_rings", r.reembed_rings}}},
      {"quads",
       {{"nx", r.nx}, {"ny", r.ny}, {"ogrid", {{"n", r.ogrid_n}, {"m", r.ogrid_m}, {"rotation_deg", r.ogrid_rotation_deg}}}, {"count", r.num_quads}, {"nodes", r.num_nodes},
        {"nodes_outside", r.pullback.nodes_outside}, {"quality", to_json(r.quality)}}},
      {"density_fidelity",
       {{"slope", r.density_fidelity.slope}, {"intercept", r.density_fidelity.intercept},
        {"r_squared", r.density_fidelity.r_squared}, {"quads", r.density_fidelity.quads}}},
      {"warnings", r.warnings},
  };
  if (r.narrow_trim)
    out["narrow_trim"] = {{"faces", r.narrow_trim->faces},
                          {"area_fraction", r.narrow_trim->area_fraction},
                          {"width", r.narrow_trim->width},
                          {"failure", r.narrow_trim->failure}};
  if (r.smoothing) {
    out["quads"]["smoothing"] = to_json(*r.smoothing);
    const EquidistributionReport& e = r.equidistribution;
    out["quads"]["equidistribution"] = {
        {"steps", e.steps}, {"std_before", e.std_before}, {"std_after", e.std_after}, {"seconds", e.seconds}};
  }
  return out;
}

json to_json(const PipelineTrace& trace) {
  json ot = json::array();
  for (const auto& it : trace.ot) ot.push_back(to_json(it));
  return {{"conformal", trace.disk_conformal ? to_json(*trace.disk_conformal) : to_json(trace.conformal)}, {"ot", ot}};
}

}  // namespace otquad::codec
