#include "server/job_document.hpp"

#include <cmath>

#include "server/http_util.hpp"
#include "server/simulation_jobs.hpp"

namespace gaitsynth::server {

using json = nlohmann::json;

namespace {

json number_or_null(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

json time_or_null(TimestampMs t) { return t > 0 ? json(rfc3339(t)) : json(nullptr); }

}  // namespace

const std::vector<std::string>& plot_names_for(JobKind kind) {
  static const std::vector<std::string> gait = {"torque-velocity", "normal-forces", "joints", "alpha", "torque-time"};
  static const std::vector<std::string> sweep = {"criterion-speed"};
  return kind == JobKind::kSweep ? sweep : gait;
}

json progress_to_json(const Progress& p, double job_elapsed_s) {
  json doc = {{"level", p.level},
              {"iteration", p.iteration},
              {"criterion", number_or_null(p.criterion)},
              {"max_violation", number_or_null(p.max_violation)},
              {"evaluations", p.evaluations},
              {"elapsed_s", job_elapsed_s},
              {"solver_elapsed_s", p.elapsed_s},
              {"start", p.start}};
  if (p.sweep_point >= 0) {
    // sweeps: the speed under way and every speed, null until solved (increasing speed order)
    doc["point"] = p.sweep_point;
    json points = json::array();
    for (const SweepPoint& s : p.sweep_points)
      points.push_back(s.done ? json{{"speed", s.speed}, {"criterion", number_or_null(s.criterion)},
                                     {"feasible", s.feasible}}
                              : json(nullptr));
    doc["points"] = std::move(points);
  }
  return doc;
}

json result_summary(const json& doc, JobKind kind) {
  if (kind == JobKind::kSweep) {
    json speeds = json::array(), criteria = json::array();
    int feasible = 0;
    for (const json& point : doc.value("points", json::array())) {
      speeds.push_back(point.value("speed", 0.0));
      criteria.push_back(point.contains("criterion") ? point["criterion"] : json(nullptr));
      feasible += point.value("feasible", false) ? 1 : 0;
    }
    return {{"points", speeds.size()}, {"feasible_points", feasible}, {"speeds", speeds}, {"criteria", criteria}};
  }
  json s = {{"feasible", doc.value("feasible", false)},
            {"defined", doc.value("defined", false)},
            {"criterion", doc.contains("criterion") ? doc["criterion"] : json(nullptr)},
            {"step_length", doc.value("step_length", 0.0)},
            {"single_support_duration", doc.value("single_support_duration", 0.0)},
            {"double_support_duration", doc.value("double_support_duration", 0.0)}};
  if (doc.contains("solver")) {
    const json& solver = doc["solver"];
    for (const char* key : {"status", "algorithm", "iterations", "evaluations", "elapsed_s"})
      if (solver.contains(key)) s[key] = solver[key];
  }
  if (doc.contains("limiting_constraint")) s["limiting_constraint"] = doc["limiting_constraint"];
  // a study cell: the neighbour whose gait it started from (server/studies.cpp)
  if (doc.contains("study") && doc["study"].is_object()) {
    const json& warm = doc["study"].value("warm_start", json(nullptr));
    s["warm_start_from"] = warm.is_object() ? warm.value("cell", json(nullptr)) : json(nullptr);
  }
  return s;
}

json job_document(const JobRecord& job, bool images) {
  const std::string self = "/v1/jobs/" + job.id;
  json doc = {{"id", job.id},
              {"kind", to_string(job.kind)},
              {"status", to_string(job.status)},
              {"request", job.request},
              {"created_at", time_or_null(job.created_at)},
              {"started_at", time_or_null(job.started_at)},
              {"finished_at", time_or_null(job.finished_at)},
              {"attempts", job.attempts},
              {"cancel_requested", job.cancel_requested},
              {"progress", job.progress.is_object() ? job.progress : json(nullptr)},
              {"error", job.error.empty() ? json(nullptr) : json(job.error)},
              {"result_summary", job.summary.is_object() ? job.summary : json(nullptr)}};
  json links = {{"self", self}, {"events", self + "/events"}};
  if (!is_finished(job.status)) links["cancel"] = self + "/cancel";
  if (job.kind == JobKind::kSimulation) {
    add_simulation_links(links, job, images);
    doc["links"] = links;
    return doc;
  }
  links["model_xml"] = self + "/model.xml";
  if (job.status == JobStatus::kSucceeded) {
    links["result"] = self + "/result";
    const bool sweep = job.kind == JobKind::kSweep;
    const bool defined = sweep || job.summary.value("defined", false);
    if (defined) {
      // a sweep's gaits are reached by the index of their speed
      const std::string point = sweep ? "?point=0" : "";
      links["trajectory"] = self + "/trajectory" + point;
      links["trajectory_csv"] = self + "/trajectory?" + (sweep ? "point=0&" : "") + "format=csv";
      if (!sweep) {
        links["virtual_constraints"] = self + "/virtual-constraints";
        links["simulations"] = self + "/simulations";  // POST: a closed-loop simulation of this gait
      }
      if (images) {
        links["animation"] = self + "/animation.gif" + point;
        links["frames"] = self + "/frames/{k}.png" + point;
        json plots = json::object();
        for (const std::string& name : plot_names_for(JobKind::kOptimize)) plots[name] = self + "/plots/" + name + ".png" + point;
        if (sweep) plots["criterion-speed"] = self + "/plots/criterion-speed.png";
        links["plots"] = plots;
      }
    }
  }
  doc["links"] = links;
  return doc;
}

}  // namespace gaitsynth::server
