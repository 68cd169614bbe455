// The shared queue's own cost per job, without the engine: insert, claim (SKIP LOCKED CTE +
// UPDATE), one lease renewal and the fenced completion with a small result, i.e. what every job
// pays on top of its optimization (docs/scale-out.md). SQLite always; PostgreSQL when
// GAITSYNTH_BENCH_PG_URL names a database this benchmark may fill (it is skipped otherwise), e.g.
//   GAITSYNTH_BENCH_PG_URL=postgresql://postgres@127.0.0.1:5432/bench build/gaitsynth_bench --benchmark_filter=Queue
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>

#include "server/http_util.hpp"
#include "server/storage.hpp"

namespace gaitsynth::server {
namespace {

const std::string kResult(2000, 'x');  // about a summary-sized document; full results are ~30 kB

void run_queue_cycle(benchmark::State& state, Storage& store) {
  long seq = 0;
  for (auto _ : state) {
    JobRecord r;
    r.id = random_token();
    r.request = {{"speed", 0.3}, {"n", ++seq}};
    r.created_at = now_ms();
    store.insert(r);
    auto claimed = store.claim("bench", 30);
    if (!claimed) {
      state.SkipWithError("nothing to claim");
      return;
    }
    store.renew(claimed->record.id, claimed->lease_token, 30);
    JobRecord done = claimed->record;
    done.status = JobStatus::kSucceeded;
    done.finished_at = now_ms();
    done.summary = {{"feasible", true}};
    if (!store.complete(done, claimed->lease_token, &kResult)) {
      state.SkipWithError("completion refused");
      return;
    }
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_QueueCycleSqlite(benchmark::State& state) {
  char pattern[] = "/tmp/gaitsynth-bench-XXXXXX";
  const std::string dir = mkdtemp(pattern);
  {
    auto store = open_sqlite_storage(dir);
    run_queue_cycle(state, *store);
  }
  std::filesystem::remove_all(dir);
}
BENCHMARK(BM_QueueCycleSqlite)->Unit(benchmark::kMicrosecond);

void BM_QueueCyclePostgres(benchmark::State& state) {
  const char* url = std::getenv("GAITSYNTH_BENCH_PG_URL");
  if (!url || !*url) {
    state.SkipWithError("GAITSYNTH_BENCH_PG_URL is not set: no PostgreSQL to measure");
    for (auto _ : state) {
    }
    return;
  }
  auto store = open_postgres_storage(url);
  run_queue_cycle(state, *store);
}
BENCHMARK(BM_QueueCyclePostgres)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace gaitsynth::server
