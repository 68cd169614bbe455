#include "server/metrics.hpp"

#include <cmath>
#include <cstdio>
#include <memory>

namespace gaitsynth::server {

namespace {

std::string number(double v) {
  if (std::isinf(v)) return v > 0 ? "+Inf" : "-Inf";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

const std::vector<double> kRequestBuckets = {0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05,
                                             0.1,    0.25,  0.5,    1,     2.5,  5,     10};
const std::vector<double> kJobBuckets = {0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30, 60, 120, 300, 600, 1800, 3600};

}  // namespace

std::string label_value(const std::string& value) {
  std::string out;
  for (char c : value) {
    if (c == '\\') out += "\\\\";
    else if (c == '"') out += "\\\"";
    else if (c == '\n') out += "\\n";
    else out += c;
  }
  return out;
}

Histogram::Histogram(std::vector<double> bounds) : bounds_(std::move(bounds)), counts_(bounds_.size() + 1, 0) {}

void Histogram::observe(double value) {
  std::lock_guard lock(mutex_);
  std::size_t i = 0;
  while (i < bounds_.size() && value > bounds_[i]) ++i;
  ++counts_[i];
  sum_ += value;
  ++count_;
}

void Histogram::write(std::string& out, const std::string& name, const std::string& labels) const {
  std::lock_guard lock(mutex_);
  const std::string sep = labels.empty() ? "" : ",";
  long cumulative = 0;
  for (std::size_t i = 0; i <= bounds_.size(); ++i) {
    cumulative += counts_[i];
    const std::string le = i < bounds_.size() ? number(bounds_[i]) : "+Inf";
    out += name + "_bucket{" + labels + sep + "le=\"" + le + "\"} " + std::to_string(cumulative) + "\n";
  }
  out += name + "_sum" + (labels.empty() ? "" : "{" + labels + "}") + " " + number(sum_) + "\n";
  out += name + "_count" + (labels.empty() ? "" : "{" + labels + "}") + " " + std::to_string(count_) + "\n";
}

Metrics::Metrics() = default;

void Metrics::http_request(const std::string& route, const std::string& method, int status, double seconds) {
  Histogram* h;
  {
    std::lock_guard lock(mutex_);
    ++requests_[{route, method, status}];
    auto& slot = request_seconds_[route];
    if (!slot) slot = std::make_unique<Histogram>(kRequestBuckets);
    h = slot.get();
  }
  h->observe(seconds);
}

void Metrics::artifact_cpu(const std::string& kind, double cpu_seconds) {
  std::lock_guard lock(mutex_);
  auto& slot = artifact_cpu_[kind];
  ++slot.first;
  slot.second += cpu_seconds;
}

void Metrics::job_finished(const std::string& kind, const std::string& status, double seconds) {
  Histogram* h;
  {
    std::lock_guard lock(mutex_);
    ++jobs_finished_[{kind, status}];
    auto& slot = job_seconds_[kind];
    if (!slot) slot = std::make_unique<Histogram>(kJobBuckets);
    h = slot.get();
  }
  h->observe(seconds);
}

void Metrics::add_collector(std::function<void(std::string&)> collector) {
  std::lock_guard lock(mutex_);
  collectors_.push_back(std::move(collector));
}

std::string Metrics::exposition() const {
  std::string out;
  std::vector<std::function<void(std::string&)>> collectors;
  {
    std::lock_guard lock(mutex_);
    out += "# HELP gaitsynth_http_requests_total HTTP requests answered, by route template, method and status.\n";
    out += "# TYPE gaitsynth_http_requests_total counter\n";
    for (const auto& [key, count] : requests_) {
      const auto& [route, method, status] = key;
      out += "gaitsynth_http_requests_total{route=\"" + label_value(route) + "\",method=\"" + label_value(method) +
             "\",status=\"" + std::to_string(status) + "\"} " + std::to_string(count) + "\n";
    }
    out += "# HELP gaitsynth_http_request_duration_seconds Time from request line to response written.\n";
    out += "# TYPE gaitsynth_http_request_duration_seconds histogram\n";
    for (const auto& [route, h] : request_seconds_)
      h->write(out, "gaitsynth_http_request_duration_seconds", "route=\"" + label_value(route) + "\"");
    out += "# HELP gaitsynth_jobs_finished_total Jobs that ended, by kind and final status.\n";
    out += "# TYPE gaitsynth_jobs_finished_total counter\n";
    for (const auto& [key, count] : jobs_finished_)
      out += "gaitsynth_jobs_finished_total{kind=\"" + key.first + "\",status=\"" + key.second + "\"} " +
             std::to_string(count) + "\n";
    out += "# HELP gaitsynth_optimization_duration_seconds Wall time of finished jobs on a worker, by kind.\n";
    out += "# TYPE gaitsynth_optimization_duration_seconds histogram\n";
    for (const auto& [kind, h] : job_seconds_)
      h->write(out, "gaitsynth_optimization_duration_seconds", "kind=\"" + kind + "\"");
    out += "# HELP gaitsynth_artifact_cpu_seconds_total CPU time computing trajectories and drawing images, by kind.\n";
    out += "# TYPE gaitsynth_artifact_cpu_seconds_total counter\n";
    for (const auto& [kind, v] : artifact_cpu_) {
      char sum[32];
      std::snprintf(sum, sizeof sum, "%.6f", v.second);
      out += "gaitsynth_artifact_cpu_seconds_total{kind=\"" + kind + "\"} " + sum + "\n";
    }
    out += "# HELP gaitsynth_artifacts_computed_total Trajectories and images computed (cache misses), by kind.\n";
    out += "# TYPE gaitsynth_artifacts_computed_total counter\n";
    for (const auto& [kind, v] : artifact_cpu_)
      out += "gaitsynth_artifacts_computed_total{kind=\"" + kind + "\"} " + std::to_string(v.first) + "\n";
    collectors = collectors_;
  }
  const auto gauge = [&](const char* name, const char* type, const char* help, long v) {
    out += std::string("# HELP ") + name + " " + help + "\n# TYPE " + name + " " + type + "\n" + name + " " +
           std::to_string(v) + "\n";
  };
  gauge("gaitsynth_http_connections_open", "gauge", "Connections being served or waiting for an HTTP thread.",
        connections_open.load());
  gauge("gaitsynth_http_connections_rejected_total", "counter", "Connections answered 503 at --max-connections.",
        connections_rejected.load());
  gauge("gaitsynth_http_connections_evicted_total", "counter",
        "Idle keep-alive connections closed to make room at --max-connections.", connections_evicted.load());
  gauge("gaitsynth_sse_streams_open", "gauge", "Open /events streams.", streams_open.load());
  gauge("gaitsynth_sse_streams_rejected_total", "counter", "/events requests refused at --max-streams.",
        streams_rejected.load());
  gauge("gaitsynth_jobs_recovered_total", "counter", "Jobs found running at start-up (re-queued or failed).",
        jobs_recovered.load());
  gauge("gaitsynth_queue_rejected_total", "counter", "Submissions refused because the queue was full.",
        queue_rejected.load());
  gauge("gaitsynth_cache_hits_total", "counter", "Artefacts served from the in-memory cache.", cache_hits.load());
  gauge("gaitsynth_cache_misses_total", "counter", "Artefacts computed because they were not cached.",
        cache_misses.load());
  for (const auto& c : collectors) c(out);
  return out;
}

}  // namespace gaitsynth::server
