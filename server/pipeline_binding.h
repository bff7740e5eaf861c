#pragma once
// The JobRunner and InputChecker backed by the core pipeline and the codec (wired in main.cpp).
#include "server/job_runner.h"

namespace otquad::server {

RunSummary run_job_with_pipeline(const Job& job, const std::filesystem::path& dir,
                                 const ProgressSink& progress, std::stop_token stop);

Admission check_upload_with_core(const std::string& mesh_bytes, const std::string& filename,
                                 const std::string& spec_text, const AdmissionLimits& limits);

}  // namespace otquad::server
