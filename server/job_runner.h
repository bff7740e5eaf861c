#pragma once
// The two seams between the service and the core pipeline, so the service is built and tested
// without it: main.cpp wires them to core (server/pipeline_binding.cpp), tests to fakes.
#include <filesystem>
#include <functional>
#include <optional>
#include <stop_token>
#include <string>

#include <nlohmann/json.hpp>

#include "core/common/progress.h"
#include "server/job.h"
#include "server/problem.h"

namespace otquad::server {

struct RunSummary {
  int ot_iterations = 0;
  int num_quads = 0;
};

// Runs one job: reads `dir`/job.mesh_file and `dir`/spec.json, reports progress through `progress`,
// stops at the next iteration once `stop` fires (throwing otquad::Cancelled), and writes the
// artifacts (result.obj, result.vtk, result.msh, result.inp, report.json, trace.json) into `dir`
// atomically. Throws InputError / SolverError / Cancelled from core.
using JobRunner = std::function<RunSummary(const Job& job, const std::filesystem::path& dir,
                                           const ProgressSink& progress, std::stop_token stop)>;

struct AdmissionLimits {
  int max_vertices = 0, max_faces = 0;
};

struct Admission {
  std::optional<ErrorCode> error;  // set: refuse with this problem
  std::string detail;
  nlohmann::json extra = nlohmann::json::object();  // e.g. {"errors": [...]} for 422
  int vertices = 0, faces = 0;
  std::string stored_name;  // "mesh.obj", "mesh.ply.gz", ... (from a fixed list, never client text)
};

// Checks an upload at submit time: format, spec, mesh size, mesh validity.
using InputChecker = std::function<Admission(const std::string& mesh_bytes, const std::string& filename,
                                             const std::string& spec_text, const AdmissionLimits& limits)>;

}  // namespace otquad::server
