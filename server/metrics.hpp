// Prometheus metrics (text exposition format 0.0.4): HTTP requests by route and status, request
// and optimization time histograms, plus gauges the JobManager and the HTTP layer report.
#pragma once

#include <array>
#include <atomic>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <tuple>
#include <vector>

namespace gaitsynth::server {

class Histogram {
 public:
  explicit Histogram(std::vector<double> bounds);
  void observe(double value);
  // `name{labels,le="..."} count` lines, then _sum and _count.
  void write(std::string& out, const std::string& name, const std::string& labels) const;

 private:
  std::vector<double> bounds_;
  mutable std::mutex mutex_;
  std::vector<long> counts_;  // per bucket (not cumulative), last = +Inf
  double sum_ = 0;
  long count_ = 0;
};

class Metrics {
 public:
  Metrics();

  // One finished HTTP request: route is the template ("/v1/jobs/{id}"), or "other".
  void http_request(const std::string& route, const std::string& method, int status, double seconds);
  // One finished optimization job of `kind` ("optimize" or "sweep") that ran `seconds`.
  void job_finished(const std::string& kind, const std::string& status, double seconds);
  // CPU time spent computing one artefact: kind "trajectory" (sampling and encoding) or "render".
  void artifact_cpu(const std::string& kind, double cpu_seconds);

  std::atomic<long> connections_open{0};
  std::atomic<long> connections_rejected{0};
  std::atomic<long> connections_evicted{0};
  std::atomic<long> streams_open{0};
  std::atomic<long> streams_rejected{0};
  std::atomic<long> jobs_recovered{0};
  std::atomic<long> queue_rejected{0};
  std::atomic<long> cache_hits{0};
  std::atomic<long> cache_misses{0};

  // Gauges read when /metrics is scraped (jobs by status, queue length, cache bytes...): each
  // callback appends complete lines (# HELP, # TYPE and samples).
  void add_collector(std::function<void(std::string&)> collector);

  std::string exposition() const;

 private:
  mutable std::mutex mutex_;
  std::map<std::tuple<std::string, std::string, int>, long> requests_;
  std::map<std::string, std::unique_ptr<Histogram>> request_seconds_;  // per route
  std::map<std::string, std::unique_ptr<Histogram>> job_seconds_;      // per kind
  std::map<std::pair<std::string, std::string>, long> jobs_finished_;  // kind, status
  std::vector<std::function<void(std::string&)>> collectors_;
  std::map<std::string, std::pair<long, double>> artifact_cpu_;  // kind: computations, CPU seconds
};

// Escapes a label value (backslash, quote, newline).
std::string label_value(const std::string& value);

}  // namespace gaitsynth::server
