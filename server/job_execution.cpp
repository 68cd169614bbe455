#include "server/job_execution.hpp"

#include "engine/io/documents.hpp"
#include "server/job_document.hpp"
#include "server/problem.hpp"
#include "server/simulation_jobs.hpp"

namespace gaitsynth::server {

using json = nlohmann::json;

namespace {

JobRequest stored_request(const JobRecord& record, const RequestLimits& limits) {
  const JobKind parse_as = record.kind == JobKind::kSweep || record.kind == JobKind::kStudyCell ? record.kind : JobKind::kOptimize;
  JobRequest request = job_request_from_json(record.request, parse_as, limits);
  if (record.warm_start_parameters.is_object()) {
    json p = record.warm_start_parameters;
    p["schema"] = io::kParametersSchema;
    request.request.warm_start = io::parameters_from_json(p, "warm_start");
  }
  return request;
}

}  // namespace

JobOutcome guarded_outcome(const std::function<void(JobOutcome&)>& work) {
  JobOutcome out;
  try {
    work(out);
  } catch (const ApiError& e) {
    out.status = JobStatus::kFailed;
    out.error = std::string("the stored request is not valid on this server: ") + e.what();
  } catch (const io::DocumentError& e) {
    out.status = JobStatus::kFailed;
    out.error = std::string("invalid request: ") + e.what();
  } catch (const std::invalid_argument& e) {
    out.status = JobStatus::kFailed;
    out.error = std::string("invalid request: ") + e.what();
  } catch (const std::exception& e) {
    out.status = JobStatus::kFailed;
    out.error = std::string("internal error: ") + e.what();
  } catch (...) {
    out.status = JobStatus::kFailed;
    out.error = "internal error";
  }
  return out;
}

RequestLimits worker_limits() {
  RequestLimits l;
  l.max_time_limit_s = 86400;
  l.max_multistart = 64;
  l.max_iterations = 10000;
  l.max_sweep_speeds = 200;
  l.max_simulation_half_steps = 200;
  l.max_simulated_time_s = 300;
  return l;
}

double job_time_budget_s(const JobRecord& record, const RequestLimits& limits, double margin_s) {
  if (record.kind == JobKind::kSimulation) return simulation_time_budget_s(record) + margin_s;
  const JobRequest request = stored_request(record, limits);
  const double optimizations = record.kind == JobKind::kSweep ? 2.0 * static_cast<double>(request.speeds.size())
                               : record.kind == JobKind::kStudyCell ? 2.0  // warm, then cold when that fails
                                                                    : 1.0;
  return request.request.solver.time_limit_s * optimizations + margin_s;
}

JobOutcome execute_job(const JobRecord& record, const RequestLimits& limits, const ProgressCallback& progress,
                       CancelToken* cancel) {
  return guarded_outcome([&](JobOutcome& out) {
    const JobRequest request = stored_request(record, limits);
    json doc;
    if (record.kind == JobKind::kSweep) {
      const std::vector<OptimizeResult> results = sweep(request.request, request.speeds, progress, cancel);
      std::vector<json> points;
      for (std::size_t i = 0; i < results.size() && i < request.speeds.size(); ++i) {
        OptimizeRequest at = request.request;
        at.speed = request.speeds[i];
        points.push_back(io::result_to_json(at, results[i]));
      }
      doc = io::sweep_to_json(request.request.coulomb_friction, points);
    } else {
      const OptimizeResult r = optimize(request.request, progress, cancel);
      doc = io::result_to_json(request.request, r);
    }
    out.result_document = doc.dump(-1, ' ', false, json::error_handler_t::replace);
    out.summary = result_summary(doc, record.kind == JobKind::kSweep ? JobKind::kSweep : JobKind::kOptimize);
  });
}

}  // namespace gaitsynth::server
