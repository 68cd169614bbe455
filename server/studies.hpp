// Design studies (docs/studies.md): a grid of robot variants × speeds, each cell a job of
// kind study_cell in the same queue and storage as every job, so that the cells of one study
// spread over every worker of every machine sharing the store. A cell is warm-started from a
// finished neighbour when one exists (same variant at the nearest speed, or the nearest value of
// one axis at the same speed), chosen when a worker starts it; the neighbour and its gait are
// recorded in the cell's result, so that the cell can be replayed exactly.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/io/study_document.hpp"
#include "server/cache.hpp"
#include "server/config.hpp"
#include "server/job_execution.hpp"
#include "server/job_manager.hpp"
#include "server/storage.hpp"

namespace gaitsynth::server {

// The result document of one study cell (throws on a bad request or an engine error).
nlohmann::json run_study_cell(Storage& storage, const JobRecord& record, const JobRequest& request,
                              const ProgressCallback& progress, CancelToken* cancel);

// Runs one study cell: finds the warm start among the finished neighbours in `storage`, then
// io::optimize_cell. Never throws (like execute_job). The result document is gaitsynth.result/1
// with a `study` block {id, index, warm_start: {from, parameters} | null}.
JobOutcome execute_study_cell(Storage& storage, const JobRecord& record, const RequestLimits& limits,
                              const ProgressCallback& progress, CancelToken* cancel);

// The row of the cells table of one cell, from its job.
io::StudyCellRow cell_row(const nlohmann::json& spec, const StudyCellJob& cell);

class Studies {
 public:
  Studies(Storage& storage, JobManager& jobs, const ServerConfig& config, ArtifactCache& cache)
      : storage_(storage), jobs_(jobs), config_(config), cache_(cache) {}

  // Validates and stores a study and queues its cells. Throws io::StudySpecError (every bad
  // field), ApiError or JobError.
  StudyRecord create(std::string_view body);
  // The study document: status, counts, progress, ETA, links. Throws ApiError 404.
  nlohmann::json document(const std::string& id);
  // A page of the cells table (JSON) from `first`; `next` is the first index of the next page or -1.
  nlohmann::json cells_page(const std::string& id, int first, int page_size, int& next);
  std::string cells_csv(const std::string& id);
  // Asks every cell that has not finished to stop (queued ones are cancelled at once).
  nlohmann::json cancel(const std::string& id);
  // Deletes a finished study, its cells and their results (409 while cells are queued or running).
  void remove(const std::string& id);
  // Whether every cell has finished (for the event stream).
  bool finished(const nlohmann::json& document) const;

  StudyRecord require(const std::string& id);
  std::vector<StudyCellJob> all_cells(const std::string& id);

 private:
  Storage& storage_;
  JobManager& jobs_;
  const ServerConfig& config_;
  ArtifactCache& cache_;
};

}  // namespace gaitsynth::server
