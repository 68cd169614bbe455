// `gaitsynth worker --store postgresql://... [--threads N]`: a stateless process that only takes
// jobs from the shared queue and runs them (docs/scale-out.md). SIGTERM/SIGINT: stop claiming, let
// running jobs finish within --shutdown-grace, hand the rest back to the queue, exit 0. Killed
// outright, it loses nothing either: its leases expire and other workers take the jobs.
#include <pthread.h>
#include <signal.h>

#include <iostream>
#include <memory>
#include <string>

#include "app/commands.hpp"
#include "server/config.hpp"
#include "server/log.hpp"
#include "server/queue_worker.hpp"
#include "server/storage.hpp"

namespace gaitsynth::app {

namespace {

struct WorkerSettings {
  std::string store;
  int threads = 1;
  double lease_s = 30;
  int max_attempts = 2;
  double poll_s = 1.5;
  double grace_s = 8;
  double deadline_margin_s = 30;
  std::string shutdown = "finish";
  std::string log_level = "info";
  std::string name;
};

int run_worker(const WorkerSettings& s) {
  server::setup_logging(s.log_level);
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);  // taken by sigwait below, in every thread
  ::signal(SIGPIPE, SIG_IGN);

  std::unique_ptr<server::Storage> storage;
  try {
    storage = server::open_postgres_storage(s.store);
  } catch (const std::exception& e) {
    std::cerr << "gaitsynth worker: " << e.what() << "\n";
    return 1;
  }
  server::QueueWorkerOptions options;
  options.threads = s.threads;
  options.lease_s = s.lease_s;
  options.max_attempts = s.max_attempts;
  options.poll_s = s.poll_s;
  options.deadline_margin_s = s.deadline_margin_s;
  options.name = s.name;
  server::QueueWorker worker(*storage, options);
  worker.start();
  server::log_event(spdlog::level::info, "worker_started",
                    {{"worker", worker.name()}, {"threads", s.threads}, {"lease_s", s.lease_s}, {"pid", static_cast<long>(::getpid())}});
  int signal_number = 0;
  sigwait(&stop_signals, &signal_number);
  server::ServerConfig modes;
  modes.shutdown = s.shutdown;
  server::log_event(spdlog::level::info, "stopping",
                    {{"signal", signal_number == SIGINT ? "SIGINT" : "SIGTERM"}, {"shutdown", s.shutdown}, {"running", worker.busy()}});
  worker.shutdown(modes.shutdown_mode(), s.grace_s);
  server::log_event(spdlog::level::info, "stopped", {{"worker", worker.name()}, {"claims", worker.claims()},
                                                      {"results_refused", worker.results_refused()}});
  spdlog::default_logger()->flush();
  return 0;
}

}  // namespace

void register_worker_command(CLI::App& app, Action& action) {
  auto s = std::make_shared<WorkerSettings>();
  CLI::App* cmd = app.add_subcommand("worker", kWorkerSummary);
  cmd->add_option("--store", s->store, "PostgreSQL URL of the shared store (as `serve --store`)")
      ->envname("GAITSYNTH_STORE")
      ->required()
      ->check([](const std::string& t) {
        return t.rfind("postgresql://", 0) == 0 || t.rfind("postgres://", 0) == 0 ? std::string()
                                                                                  : std::string("must be a postgresql:// URL");
      });
  cmd->add_option("--threads", s->threads, "jobs run at once (one engine thread each)")
      ->envname("GAITSYNTH_WORKER_THREADS")
      ->check(CLI::Range(1, 64));
  cmd->add_option("--lease", s->lease_s, "lease of a running job [s], renewed every third of it (as `serve --lease`)")
      ->envname("GAITSYNTH_LEASE")
      ->check(CLI::Range(0.5, 3600.0));
  cmd->add_option("--max-attempts", s->max_attempts, "starts of a job before one whose lease expired is failed")
      ->envname("GAITSYNTH_MAX_ATTEMPTS")
      ->check(CLI::Range(1, 100));
  cmd->add_option("--poll", s->poll_s, "idle workers look at the queue at least this often [s] (NOTIFY wakes them sooner)")
      ->envname("GAITSYNTH_POLL")
      ->check(CLI::Range(0.05, 60.0));
  cmd->add_option("--shutdown", s->shutdown, "running jobs on SIGTERM/SIGINT: finish (within --shutdown-grace, then release), requeue, cancel")
      ->envname("GAITSYNTH_SHUTDOWN")
      ->check(CLI::IsMember({"finish", "requeue", "cancel"}));
  cmd->add_option("--shutdown-grace", s->grace_s, "how long `finish` waits for running jobs [s]")
      ->envname("GAITSYNTH_SHUTDOWN_GRACE")
      ->check(CLI::Range(0.0, 3600.0));
  cmd->add_option("--job-deadline-margin", s->deadline_margin_s, "a job still running this long past its time limit is stopped [s]")
      ->envname("GAITSYNTH_JOB_DEADLINE_MARGIN")
      ->check(CLI::Range(1.0, 3600.0));
  cmd->add_option("--name", s->name, "name in the jobs table and the log (default host:pid)")->envname("GAITSYNTH_WORKER_NAME");
  cmd->add_option("--log-level", s->log_level, "JSON-lines log on stderr")
      ->envname("GAITSYNTH_LOG_LEVEL")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "off"}));
  cmd->callback([s, &action] { action = [s] { return run_worker(*s); }; });
}

}  // namespace gaitsynth::app
