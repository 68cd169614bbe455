// In-process costs on the server's request path (Google Benchmark): parsing and validating a job
// body, building the job document, matching a route, a cache hit. The HTTP figures come from
// bench/server_load.sh (wrk on loopback).
#include <benchmark/benchmark.h>

#include "server/cache.hpp"
#include "server/job_document.hpp"
#include "server/requests.hpp"
#include "server/routes.hpp"

namespace gaitsynth::server {
namespace {

const char* kBody =
    R"({"speed": 0.45, "coulomb_friction": true, "robot": {"links": {"torso": {"mass": 12.5}}},
        "limits": {"friction_coefficient": 0.8}, "solver": {"time_limit_s": 10, "multistart": 2}})";

void BM_ParseJobRequest(benchmark::State& state) {
  const RequestLimits limits;
  for (auto _ : state) benchmark::DoNotOptimize(parse_job_request(kBody, JobKind::kOptimize, limits));
}
BENCHMARK(BM_ParseJobRequest);

void BM_JobDocument(benchmark::State& state) {
  JobRecord job;
  job.id = "0123456789abcdef0123456789abcdef";
  job.status = JobStatus::kSucceeded;
  job.request = nlohmann::json::parse(kBody);
  job.created_at = job.started_at = job.finished_at = 1700000000000;
  job.attempts = 1;
  job.progress = {{"level", 5}, {"iteration", 117}, {"criterion", 4710.3}, {"max_violation", 1e-9},
                  {"evaluations", 412}, {"elapsed_s", 0.95}, {"solver_elapsed_s", 0.9}, {"start", 0}};
  job.summary = {{"feasible", true}, {"defined", true}, {"criterion", 4704.8}, {"step_length", 0.28},
                 {"single_support_duration", 0.87}, {"double_support_duration", 0.07}, {"status", "optimal"}};
  for (auto _ : state) benchmark::DoNotOptimize(job_document(job, true).dump());
}
BENCHMARK(BM_JobDocument);

void BM_MatchRoute(benchmark::State& state) {
  const std::string path = "/v1/jobs/0123456789abcdef0123456789abcdef/trajectory";
  for (auto _ : state) benchmark::DoNotOptimize(match_route("GET", path));
}
BENCHMARK(BM_MatchRoute);

void BM_CacheHit(benchmark::State& state) {
  Metrics metrics;
  ArtifactCache cache(64 << 20, metrics);
  for (int i = 0; i < 1000; ++i)
    cache.put("job" + std::to_string(i) + "/trajectory/-/2/0.005/json",
              std::make_shared<const CachedBody>(CachedBody{std::string(4096, 'x'), "application/json", "\"e\""}));
  const std::string key = "job500/trajectory/-/2/0.005/json";
  for (auto _ : state) benchmark::DoNotOptimize(cache.get(key));
}
BENCHMARK(BM_CacheHit);

}  // namespace
}  // namespace gaitsynth::server
