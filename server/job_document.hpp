// The job document of the HTTP API (docs/api.md §4): what GET /v1/jobs/{id} answers, what POST answers
// with 202 and what each SSE event carries.
#pragma once

#include <nlohmann/json.hpp>

#include "engine/optimizer.hpp"
#include "server/job.hpp"

namespace gaitsynth::server {

// `images`: whether the animation, frame and plot links are offered (render layer built in).
nlohmann::json job_document(const JobRecord& job, bool images);

// {level, iteration, criterion (null when undefined), max_violation, evaluations, elapsed_s, start}.
nlohmann::json progress_to_json(const Progress& progress, double job_elapsed_s);

// Summary of a result document (gaitsynth.result/1 or gaitsynth.sweep/1) for the job document.
nlohmann::json result_summary(const nlohmann::json& result_document, JobKind kind);

// The plots offered for a job of `kind` (render's names).
const std::vector<std::string>& plot_names_for(JobKind kind);

}  // namespace gaitsynth::server
