// Configuration of `gaitsynth serve`. Every setting is described once, in `config_fields()`
// (config.cpp): its flag, its environment variable, unit, default, range and meaning. The command
// line (app/serve_command.cpp), the validation messages and the table in server/README.md all come
// from that list (a test checks the README against it).
#pragma once

#include <string>
#include <vector>

#include "server/requests.hpp"

namespace gaitsynth::server {

// What to do with running jobs on SIGTERM/SIGINT.
enum class ShutdownMode {
  kFinish,   // let them finish, up to shutdown_grace_s; then stop and re-queue the rest
  kRequeue,  // stop them now and re-queue them (they run again at the next start)
  kCancel,   // stop them now and mark them cancelled
};

struct ServerConfig {
  std::string host = "127.0.0.1";
  int port = 8080;                // 0: any free port (see port_file)
  std::string port_file;          // when set, the bound port is written here once listening
  std::string data_dir = "data";  // holds gaitsynth.db (SQLite, WAL)
  std::string store;              // postgresql://... : the shared store instead of data_dir
  double lease_s = 30;            // queue lease of a running job (shared store)
  std::string web_dir;            // static front-end; default: the source tree's web/
  int workers = 1;                // optimization threads (0: an API front end of a shared store)
  int queue_length = 64;          // jobs waiting for a worker before 503
  std::string token;              // bearer token required on /v1/* and /metrics when set
  std::string log_level = "info";
  int http_threads = 16;          // connection handlers kept ready; more start on demand
  int max_connections = 256;      // open + waiting connections before new ones get 503
  int max_client_connections = 64;  // of those, from one peer address (0: no limit)
  int max_streams = 8;            // concurrent SSE streams (each holds an HTTP thread)
  double stream_timeout_s = 300;  // an SSE stream ends after this long
  double read_timeout_s = 10;     // per read of a request (headers and body)
  double keep_alive_timeout_s = 5;
  long max_body_bytes = 65536;    // request bodies, checked before reading
  int max_attempts = 2;           // starts of a job before an interrupted one is failed
  std::string shutdown = "finish";  // finish | requeue | cancel
  double shutdown_grace_s = 8;
  int render_threads = 1;         // threads that draw PNG/GIF (each owns a GL context)
  long cache_bytes = 128L << 20;  // trajectories, images and job documents kept in memory
  double job_deadline_margin_s = 30;  // a job still running this long past its time limit is stopped
  RequestLimits limits;

  ShutdownMode shutdown_mode() const;
};

// One configuration setting, described once.
struct ConfigField {
  std::string flag;         // "--port"
  std::string env;          // "GAITSYNTH_PORT"
  std::string unit;         // "", "s", "bytes", ...
  std::string range;        // "[1, 64]" or the allowed words
  std::string description;
  // Reads and writes the setting as text (what CLI11 and the environment give).
  std::string (*get)(const ServerConfig&);
  // Returns an error message, empty when the text was accepted.
  std::string (*set)(ServerConfig&, const std::string& text);
};

const std::vector<ConfigField>& config_fields();

// Cross-field checks after every setting was applied (e.g. max_streams < http_threads).
// Returns an error message naming the flag, empty when the configuration is usable.
std::string check_config(const ServerConfig& config);

// The Markdown table of config_fields() for server/README.md.
std::string config_table_markdown();

}  // namespace gaitsynth::server
