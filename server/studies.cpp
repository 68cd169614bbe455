#include "server/studies.hpp"

#include <algorithm>
#include <climits>
#include <cmath>

#include "engine/io/documents.hpp"
#include "server/http_util.hpp"
#include "server/job_document.hpp"
#include "server/job_errors.hpp"
#include "server/log.hpp"
#include "server/problem.hpp"
#include "server/requests.hpp"

namespace gaitsynth::server {

using json = nlohmann::json;

namespace {

double number_or_nan(const json& v) { return v.is_number() ? v.get<double>() : std::nan(""); }

}  // namespace

json run_study_cell(Storage& storage, const JobRecord& record, const JobRequest& request, const ProgressCallback& progress,
                    CancelToken* cancel) {
    const json& place = record.request.at("study");
    const std::string study_id = place.at("id").get<std::string>();
    const std::vector<int> grid = place.at("grid").get<std::vector<int>>();
    const std::vector<int> shape = place.at("shape").get<std::vector<int>>();

    // the warm start: the first feasible finished neighbour, in the order of preference
    const std::vector<int> candidates = io::neighbour_cells(grid, shape);
    std::optional<Parameters> warm;
    json warm_doc = nullptr;
    const std::vector<StudyCellJob> done = storage.succeeded_study_cells(study_id, candidates);
    for (int index : candidates) {
      const auto it = std::find_if(done.begin(), done.end(), [&](const StudyCellJob& c) { return c.index == index; });
      if (it == done.end() || !it->job.summary.value("feasible", false)) continue;
      const auto stored = storage.result(it->job.id);
      if (!stored) continue;
      const json doc = json::parse(stored->document, nullptr, false);
      if (!doc.is_object() || !doc.contains("parameters")) continue;
      json p = doc["parameters"];
      p["schema"] = io::kParametersSchema;
      warm = io::parameters_from_json(p, "warm_start");
      warm_doc = {{"from", it->job.id}, {"cell", index}, {"parameters", doc["parameters"]}};
      break;
    }

    const OptimizeResult r = io::optimize_cell(request.request, warm, progress, cancel);
    json doc = io::result_to_json(request.request, r);
    doc["study"] = {{"id", study_id}, {"index", place.at("index")}, {"warm_start", warm_doc}};
    return doc;
}

JobOutcome execute_study_cell(Storage& storage, const JobRecord& record, const RequestLimits& limits,
                              const ProgressCallback& progress, CancelToken* cancel) {
  return guarded_outcome([&](JobOutcome& out) {
    const JobRequest request = job_request_from_json(record.request, JobKind::kStudyCell, limits);
    const json doc = run_study_cell(storage, record, request, progress, cancel);
    out.result_document = doc.dump(-1, ' ', false, json::error_handler_t::replace);
    out.summary = result_summary(doc, JobKind::kStudyCell);
  });
}

io::StudyCellRow cell_row(const json& spec, const StudyCellJob& cell) {
  io::StudyCellRow row;
  row.index = cell.index;
  // the place in the grid from the index, the speed fastest
  const json& axes = spec.at("axes");
  const json& speeds = spec.at("speeds");
  int rest = cell.index;
  const int s = rest % static_cast<int>(speeds.size());
  rest /= static_cast<int>(speeds.size());
  row.values.assign(axes.size(), 0);
  for (std::size_t d = axes.size(); d-- > 0;) {
    const json& values = axes[d].at("values");
    row.values[d] = values[static_cast<std::size_t>(rest % static_cast<int>(values.size()))].get<double>();
    rest /= static_cast<int>(values.size());
  }
  row.speed = speeds[static_cast<std::size_t>(s)].get<double>();
  row.status = to_string(cell.job.status);
  const json& sum = cell.job.summary;
  if (cell.job.status == JobStatus::kSucceeded && sum.is_object()) {
    row.has_result = true;
    row.feasible = sum.value("feasible", false);
    row.criterion = number_or_nan(sum.value("criterion", json(nullptr)));
    row.step_length = sum.value("step_length", 0.0);
    row.ss_duration = sum.value("single_support_duration", 0.0);
    row.ds_duration = sum.value("double_support_duration", 0.0);
    row.elapsed_s = sum.value("elapsed_s", 0.0);
    row.limiting_constraint = sum.value("limiting_constraint", std::string());
  }
  return row;
}

StudyRecord Studies::create(std::string_view body) {
  const RequestLimits& limits = config_.limits;
  const json doc = parse_json_body(body, limits.max_json_depth);
  io::StudyLimits study_limits;
  study_limits.max_cells = limits.max_study_cells;
  study_limits.min_speed = limits.min_speed;
  study_limits.max_speed = limits.max_speed;
  const io::StudySpec spec = io::study_spec_from_json(doc, study_limits);

  StudyRecord study;
  study.id = random_token();
  study.created_at = now_ms();
  study.cells = static_cast<int>(spec.cell_count());
  json axes = json::array();
  for (const io::StudyAxis& a : spec.axes) axes.push_back({{"field", a.field}, {"values", a.values}});
  study.spec = {{"name", doc.value("name", std::string())}, {"base", spec.base}, {"axes", axes}, {"speeds", spec.speeds},
                {"shape", spec.shape()}};

  // every cell is a job request of its own, checked by the same parser as any job
  std::vector<JobRecord> cells;
  cells.reserve(static_cast<std::size_t>(study.cells));
  for (const io::StudyCell& c : io::study_cells(spec)) {
    json request = {{"speed", c.speed}, {"robot", c.robot}, {"limits", c.limits},
                    {"study", {{"id", study.id}, {"index", c.index}, {"grid", c.grid}, {"shape", spec.shape()}}}};
    for (const char* key : {"coulomb_friction", "solver"})
      if (spec.base.contains(key)) request[key] = spec.base[key];
    try {
      job_request_from_json(request, JobKind::kStudyCell, limits);
    } catch (const ApiError& e) {
      // name the field as the study has it: the base, or the axes that made this cell
      std::string field = e.field();
      if (field.rfind("solver", 0) == 0 || field.rfind("coulomb_friction", 0) == 0) field = "base." + field;
      else if (field.rfind("speed", 0) == 0) field = "speeds";
      else if (!field.empty()) field = "axes";
      std::string at;
      for (std::size_t i = 0; i < spec.axes.size(); ++i)
        at += spec.axes[i].field + " = " + io::number_text(c.values[i]) + ", ";
      throw io::StudySpecError({{field, "the cell " + at + "speed " + io::number_text(c.speed) + " cannot run: " + e.detail()}});
    }
    JobRecord job;
    job.id = random_token();
    job.kind = JobKind::kStudyCell;
    job.status = JobStatus::kQueued;
    job.request = std::move(request);
    job.created_at = study.created_at;
    cells.push_back(std::move(job));
  }
  jobs_.submit_study(study, cells);
  log_event(spdlog::level::info, "study", {{"id", study.id}, {"cells", study.cells}, {"status", "queued"}});
  return study;
}

StudyRecord Studies::require(const std::string& id) {
  auto study = storage_.study(id);
  if (!study) throw not_found("there is no study " + id);
  return std::move(*study);
}

std::vector<StudyCellJob> Studies::all_cells(const std::string& id) { return storage_.study_cells(id, 0, INT_MAX); }

json Studies::document(const std::string& id) {
  const StudyRecord study = require(id);
  const std::vector<StudyCellJob> cells = all_cells(id);
  long queued = 0, running = 0, done = 0, feasible = 0, failed = 0, cancelled = 0;
  TimestampMs first_start = 0, last_finish = 0;
  for (const StudyCellJob& c : cells) {
    switch (c.job.status) {
      case JobStatus::kQueued: ++queued; break;
      case JobStatus::kRunning: ++running; break;
      case JobStatus::kSucceeded:
        ++done;
        feasible += c.job.summary.value("feasible", false) ? 1 : 0;
        break;
      case JobStatus::kFailed: ++failed; break;
      case JobStatus::kCancelled: ++cancelled; break;
    }
    if (c.job.started_at > 0 && (first_start == 0 || c.job.started_at < first_start)) first_start = c.job.started_at;
    last_finish = std::max(last_finish, c.job.finished_at);
  }
  const long total = static_cast<long>(cells.size());
  const long finished = done + failed + cancelled;
  std::string status = "running";
  if (finished == total) status = study.cancel_requested ? "cancelled" : "succeeded";
  else if (queued == total) status = "queued";
  // ETA from the rate the cells have been finishing at since the first one started (however many
  // workers there are, wherever they run)
  json eta = nullptr;
  const TimestampMs now = now_ms();
  if (finished == total) eta = 0.0;
  else if (finished > 0 && first_start > 0 && now > first_start)
    eta = static_cast<double>(total - finished) * (static_cast<double>(now - first_start) / 1000.0) / static_cast<double>(finished);
  const std::string self = "/v1/studies/" + id;
  json doc = {{"id", id},
              {"status", status},
              {"name", study.spec.value("name", std::string())},
              {"created_at", rfc3339(study.created_at)},
              {"cells", total},
              {"axes", study.spec["axes"]},
              {"speeds", study.spec["speeds"]},
              {"base", study.spec["base"]},
              {"counts",
               {{"queued", queued}, {"running", running}, {"done", done}, {"feasible", feasible}, {"failed", failed},
                {"cancelled", cancelled}}},
              {"progress", total ? static_cast<double>(finished) / static_cast<double>(total) : 1.0},
              {"eta_s", eta},
              {"elapsed_s", first_start > 0 ? static_cast<double>((finished == total ? last_finish : now) - first_start) / 1000.0 : 0.0},
              {"cancel_requested", study.cancel_requested}};
  json links = {{"self", self}, {"cells", self + "/cells"}, {"cells_csv", self + "/cells?format=csv"}, {"events", self + "/events"}};
  if (finished != total) links["cancel"] = self + "/cancel";
  links["plots"] = {{"heatmap", self + "/plots/heatmap.png"}, {"curves", self + "/plots/curves.png"},
                    {"frontier", self + "/plots/frontier.png"}};
  doc["links"] = links;
  return doc;
}

json Studies::cells_page(const std::string& id, int first, int page_size, int& next) {
  const StudyRecord study = require(id);
  const std::vector<StudyCellJob> cells = storage_.study_cells(id, first, page_size + 1);
  json list = json::array();
  next = -1;
  for (std::size_t i = 0; i < cells.size(); ++i) {
    if (static_cast<int>(i) == page_size) {
      next = cells[i].index;
      break;
    }
    const io::StudyCellRow row = cell_row(study.spec, cells[i]);
    json values = json::object();
    for (std::size_t d = 0; d < row.values.size(); ++d) values[study.spec["axes"][d]["field"].get<std::string>()] = row.values[d];
    json cell = {{"index", row.index}, {"job", cells[i].job.id}, {"values", values}, {"speed", row.speed}, {"status", row.status}};
    if (row.has_result) {
      cell["feasible"] = row.feasible;
      cell["criterion"] = std::isfinite(row.criterion) ? json(row.criterion) : json(nullptr);
      cell["step_length"] = row.step_length;
      cell["single_support_duration"] = row.ss_duration;
      cell["double_support_duration"] = row.ds_duration;
      cell["limiting_constraint"] = row.limiting_constraint.empty() ? json(nullptr) : json(row.limiting_constraint);
      cell["elapsed_s"] = row.elapsed_s;
      cell["warm_start_from"] = cells[i].job.summary.value("warm_start_from", json(nullptr));
    }
    if (!cells[i].job.error.empty() && is_finished(cells[i].job.status) && !row.has_result) cell["error"] = cells[i].job.error;
    cell["links"] = {{"job", "/v1/jobs/" + cells[i].job.id}};
    list.push_back(std::move(cell));
  }
  return {{"cells", std::move(list)}};
}

std::string Studies::cells_csv(const std::string& id) {
  const StudyRecord study = require(id);
  std::vector<std::string> fields;
  for (const json& a : study.spec["axes"]) fields.push_back(a["field"].get<std::string>());
  std::vector<io::StudyCellRow> rows;
  for (const StudyCellJob& c : all_cells(id)) rows.push_back(cell_row(study.spec, c));
  return io::study_cells_csv(fields, rows);
}

json Studies::cancel(const std::string& id) {
  require(id);
  storage_.request_study_cancel(id);
  int asked = 0;
  for (const StudyCellJob& c : all_cells(id)) {
    if (is_finished(c.job.status)) continue;
    try {
      jobs_.cancel(c.job.id);
      ++asked;
    } catch (const JobError&) {
      // finished meanwhile
    }
  }
  log_event(spdlog::level::info, "study_cancel_requested", {{"id", id}, {"cells", asked}});
  return document(id);
}

void Studies::remove(const std::string& id) {
  require(id);
  const std::vector<StudyCellJob> cells = all_cells(id);
  long active = 0;
  for (const StudyCellJob& c : cells) active += is_finished(c.job.status) ? 0 : 1;
  if (active > 0)
    throw ApiError(409, "study_active",
                   "study " + id + " has " + std::to_string(active) + " cells queued or running; cancel it before deleting it");
  for (const StudyCellJob& c : cells) {
    try {
      jobs_.remove(c.job.id);  // the job caches forget it too
    } catch (const JobError&) {
      // already gone
    }
  }
  storage_.remove_study(id);
  log_event(spdlog::level::info, "study_deleted", {{"id", id}});
}

bool Studies::finished(const json& document) const {
  const std::string s = document.value("status", std::string());
  return s == "succeeded" || s == "cancelled";
}

}  // namespace gaitsynth::server
