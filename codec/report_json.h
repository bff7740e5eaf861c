#pragma once
// Reports and traces of core as JSON (proto/schemas/report.schema.json, trace.schema.json).
#include <nlohmann/json.hpp>

#include "core/conformal/disk_map.h"
#include "core/conformal/rectangle_map.h"
#include "core/pipeline/pipeline.h"
#include "core/quad/quad_smoothing.h"

namespace otquad::codec {

nlohmann::json to_json(const Summary& summary);
nlohmann::json to_json(const ConformalReport& report);
nlohmann::json to_json(const DiskMapReport& report);
nlohmann::json to_json(const OtIteration& record);
// A bare OT solve (`otquad ot-solve`): the run's totals and one record per Newton iteration.
nlohmann::json to_json(const OtResult& result, const OtProblem& problem, const OtOptions& options);
nlohmann::json to_json(const QuadQuality& quality);
// The quad-quality post-pass (report.schema.json: quads.smoothing).
nlohmann::json to_json(const QuadSmoothingReport& report);
nlohmann::json to_json(const PipelineReport& report);
nlohmann::json to_json(const PipelineTrace& trace);

}  // namespace otquad::codec
