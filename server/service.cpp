#include "server/service.hpp"

#include <malloc.h>
#include <pthread.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <thread>

#include "server/artifacts.hpp"
#include "server/cache.hpp"
#include "server/http_server.hpp"
#include "server/http_util.hpp"
#include "server/job_manager.hpp"
#include "server/log.hpp"
#include "server/metrics.hpp"
#include "server/storage.hpp"

#ifndef GAITSYNTH_WEB_DIR
#define GAITSYNTH_WEB_DIR ""
#endif

namespace gaitsynth::server {

namespace {

bool is_loopback(const std::string& host) {
  return host == "127.0.0.1" || host == "localhost" || host == "::1" || host.rfind("127.", 0) == 0;
}

// Written to a temporary name and renamed, so that a reader never sees a partial number.
void write_port_file(const std::string& path, int port) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp);
    if (!out) throw std::runtime_error("cannot write the port file " + path);
    out << port << "\n";
  }
  std::filesystem::rename(tmp, path);
}

void add_collectors(Metrics& metrics, Storage& storage, JobManager& jobs, ArtifactCache& cache, const ServerConfig& config) {
  metrics.add_collector([&storage, &jobs, &cache, &config](std::string& out) {
    out += "# HELP gaitsynth_jobs Jobs in the storage, by status.\n# TYPE gaitsynth_jobs gauge\n";
    for (const auto& [status, count] : storage.count_by_status())
      out += std::string("gaitsynth_jobs{status=\"") + to_string(status) + "\"} " + std::to_string(count) + "\n";
    out += "# HELP gaitsynth_queue_length Single jobs waiting for a worker.\n# TYPE gaitsynth_queue_length gauge\n";
    out += "gaitsynth_queue_length " + std::to_string(jobs.queue_length()) + "\n";
    out += "# HELP gaitsynth_study_cells_waiting Study cells waiting behind the single jobs.\n"
           "# TYPE gaitsynth_study_cells_waiting gauge\n";
    out += "gaitsynth_study_cells_waiting " + std::to_string(jobs.study_cells_waiting()) + "\n";
    out += "# HELP gaitsynth_queue_capacity Jobs that may wait (--queue-length).\n# TYPE gaitsynth_queue_capacity gauge\n";
    out += "gaitsynth_queue_capacity " + std::to_string(config.queue_length) + "\n";
    out += "# HELP gaitsynth_workers Worker threads.\n# TYPE gaitsynth_workers gauge\n";
    out += "gaitsynth_workers " + std::to_string(config.workers) + "\n";
    out += "# HELP gaitsynth_workers_busy Workers running a job.\n# TYPE gaitsynth_workers_busy gauge\n";
    out += "gaitsynth_workers_busy " + std::to_string(jobs.busy_workers()) + "\n";
    out += "# HELP gaitsynth_cache_bytes Bytes held by the artefact cache.\n# TYPE gaitsynth_cache_bytes gauge\n";
    out += "gaitsynth_cache_bytes " + std::to_string(cache.bytes()) + "\n";
    out += "# HELP gaitsynth_leases_expired_total Leases of dead or stalled workers this process took back.\n"
           "# TYPE gaitsynth_leases_expired_total counter\n";
    out += "gaitsynth_leases_expired_total " + std::to_string(storage.leases_expired()) + "\n";
    out += "# HELP gaitsynth_claims_total Jobs this process's workers took from the queue.\n"
           "# TYPE gaitsynth_claims_total counter\n";
    out += "gaitsynth_claims_total " + std::to_string(jobs.claims()) + "\n";
  });
}

}  // namespace

int run_service(ServerConfig config) {
  setup_logging(config.log_level);
  if (config.web_dir.empty()) config.web_dir = GAITSYNTH_WEB_DIR;

  // Signals are taken by sigwait below: block them in every thread (threads inherit the mask).
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);
  ::signal(SIGPIPE, SIG_IGN);

  // A few malloc arenas, not eight per core: the HTTP threads start on demand, and each arena
  // would keep the peak of its own large responses.
  ::mallopt(M_ARENA_MAX, 4);
  const auto storage = open_storage(config.store, config.data_dir);
  Metrics metrics;
  ArtifactCache cache(static_cast<std::size_t>(config.cache_bytes), metrics);
  JobManager jobs(*storage, config, metrics, cache);
  Artifacts artifacts(*storage, config, cache, &metrics);
  HttpServer http(config, jobs, artifacts, metrics, *storage, cache);
  add_collectors(metrics, *storage, jobs, cache, config);

  const int port = http.bind();
  const RecoveryReport recovered = jobs.start();
  if (!is_loopback(config.host) && config.token.empty())
    log_event(spdlog::level::warn, "no_token",
              {{"host", config.host}, {"advice", "listening beyond loopback without --token: anyone who can reach it may submit jobs"}});
  if (!config.port_file.empty()) write_port_file(config.port_file, port);
  log_event(spdlog::level::info, "listening",
            {{"host", config.host},
             {"port", port},
             {"data", config.store.empty() ? config.data_dir : std::string("(shared store)")},
             {"store", storage->backend()},
             {"workers", config.workers},
             {"queue_length", config.queue_length},
             {"requeued", recovered.requeued.size()},
             {"failed", recovered.failed.size()},
             {"images", Artifacts::images_available()},
             {"pid", static_cast<long>(::getpid())}});

  std::atomic<bool> stopping{false}, failed{false};
  std::thread listener([&] {
    const bool ok = http.listen();
    if (!stopping) {
      failed = true;  // the listener ended on its own: an error ('ok' is false) or a stray stop
      (void)ok;
      ::kill(::getpid(), SIGTERM);  // wake the sigwait below
    }
  });

  int signal_number = 0;
  sigwait(&stop_signals, &signal_number);
  stopping = true;
  log_event(spdlog::level::info, "stopping",
            {{"signal", signal_number == SIGINT ? "SIGINT" : signal_number == SIGTERM ? "SIGTERM" : "?"},
             {"shutdown", config.shutdown}});
  http.stop();
  listener.join();
  jobs.shutdown(config.shutdown_mode(), config.shutdown_grace_s);
  storage->checkpoint();
  log_event(failed ? spdlog::level::err : spdlog::level::info, "stopped", {{"clean", !failed.load()}});
  spdlog::default_logger()->flush();
  return failed ? 1 : 0;
}

}  // namespace gaitsynth::server
