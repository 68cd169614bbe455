#include "server/config.hpp"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>

#include "engine/io/documents.hpp"

namespace gaitsynth::server {

namespace {


template <class Int>
std::string parse_integer(const std::string& text, long long lo, long long hi, Int& out) {
  errno = 0;
  char* end = nullptr;
  const long long v = std::strtoll(text.c_str(), &end, 10);
  if (text.empty() || *end != '\0' || errno == ERANGE) return "expected an integer, got \"" + text + "\"";
  if (v < lo || v > hi) return "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " + text;
  out = static_cast<Int>(v);
  return "";
}

std::string parse_real(const std::string& text, double lo, double hi, double& out) {
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || *end != '\0' || errno == ERANGE || !std::isfinite(v)) return "expected a number, got \"" + text + "\"";
  if (v < lo || v > hi) return "must be in [" + io::number_text(lo) + ", " + io::number_text(hi) + "], got " + text;
  out = v;
  return "";
}

std::string parse_word(const std::string& text, std::initializer_list<const char*> words, std::string& out) {
  for (const char* w : words)
    if (text == w) {
      out = text;
      return "";
    }
  std::string list;
  for (const char* w : words) list += (list.empty() ? "" : ", ") + std::string(w);
  return "must be one of " + list + ", got \"" + text + "\"";
}

#define GS_INT(flag, env, unit, lo, hi, member, text)                                                     \
  ConfigField {                                                                                           \
    flag, env, unit, "[" #lo ", " #hi "]", text,                                                          \
        [](const ServerConfig& c) { return std::to_string(c.member); },                                   \
        [](ServerConfig& c, const std::string& t) { return parse_integer(t, lo, hi, c.member); }          \
  }
#define GS_REAL(flag, env, unit, lo, hi, member, text)                                                    \
  ConfigField {                                                                                           \
    flag, env, unit, "[" #lo ", " #hi "]", text,                                                          \
        [](const ServerConfig& c) { return io::number_text(c.member); },                                    \
        [](ServerConfig& c, const std::string& t) { return parse_real(t, lo, hi, c.member); }             \
  }

}  // namespace

ShutdownMode ServerConfig::shutdown_mode() const {
  if (shutdown == "cancel") return ShutdownMode::kCancel;
  if (shutdown == "requeue") return ShutdownMode::kRequeue;
  return ShutdownMode::kFinish;
}

const std::vector<ConfigField>& config_fields() {
  static const std::vector<ConfigField> fields = {
      ConfigField{"--host", "GAITSYNTH_HOST", "", "address", "address to listen on; keep 127.0.0.1 unless a token is set",
                  [](const ServerConfig& c) { return c.host; },
                  [](ServerConfig& c, const std::string& t) -> std::string {
                    if (t.empty() || t.size() > 255) return "must be a host name or address";
                    c.host = t;
                    return "";
                  }},
      GS_INT("--port", "GAITSYNTH_PORT", "", 0, 65535, port, "TCP port; 0 picks a free one (see --port-file)"),
      ConfigField{"--port-file", "GAITSYNTH_PORT_FILE", "", "path", "write the bound port to this file once listening",
                  [](const ServerConfig& c) { return c.port_file; },
                  [](ServerConfig& c, const std::string& t) -> std::string {
                    c.port_file = t;
                    return "";
                  }},
      ConfigField{"--data", "GAITSYNTH_DATA", "", "directory", "data directory: gaitsynth.db (SQLite, WAL) lives here",
                  [](const ServerConfig& c) { return c.data_dir; },
                  [](ServerConfig& c, const std::string& t) -> std::string {
                    if (t.empty()) return "must be a directory";
                    c.data_dir = t;
                    return "";
                  }},
      ConfigField{"--store", "GAITSYNTH_STORE", "", "postgresql://...",
                  "shared PostgreSQL store (libpq URL) for several serve and worker processes; empty: SQLite in --data",
                  [](const ServerConfig& c) { return c.store.empty() ? std::string() : std::string("(set)"); },
                  [](ServerConfig& c, const std::string& t) -> std::string {
                    if (!t.empty() && t.rfind("postgresql://", 0) != 0 && t.rfind("postgres://", 0) != 0)
                      return "must be a postgresql:// URL, got \"" + t.substr(0, 40) + "\"";
                    c.store = t;
                    return "";
                  }},
      GS_REAL("--lease", "GAITSYNTH_LEASE", "s", 0.5, 3600, lease_s,
              "lease of a running job in the shared queue, renewed every third of it; a job whose worker stops renewing runs again after it"),
      ConfigField{"--web", "GAITSYNTH_WEB", "", "directory", "static front-end served at / (default: the source tree's web/)",
                  [](const ServerConfig& c) { return c.web_dir; },
                  [](ServerConfig& c, const std::string& t) -> std::string {
                    c.web_dir = t;
                    return "";
                  }},
      GS_INT("--workers", "GAITSYNTH_WORKERS", "threads", 0, 64, workers,
             "optimization worker threads; 0 (with --store): an API front end, `gaitsynth worker` runs the jobs"),
      GS_INT("--queue-length", "GAITSYNTH_QUEUE_LENGTH", "jobs", 1, 100000, queue_length,
             "single jobs waiting for a worker (study cells wait behind them, uncounted); beyond it POST answers 503 with Retry-After"),
      ConfigField{"--token", "GAITSYNTH_TOKEN", "", "8 to 256 printable characters",
                  "bearer token required on /v1/* and /metrics (`Authorization: Bearer ...`); empty: none",
                  [](const ServerConfig& c) { return c.token.empty() ? std::string() : std::string("(set)"); },
                  [](ServerConfig& c, const std::string& t) -> std::string {
                    if (t.empty()) {
                      c.token.clear();
                      return "";
                    }
                    if (t.size() < 8 || t.size() > 256) return "must be 8 to 256 characters";
                    for (char ch : t)
                      if (ch <= 0x20 || ch >= 0x7f) return "must be printable ASCII without spaces";
                    c.token = t;
                    return "";
                  }},
      ConfigField{"--log-level", "GAITSYNTH_LOG_LEVEL", "", "trace, debug, info, warn, error, off",
                  "structured (JSON lines) log on stderr: one line per request and per job transition",
                  [](const ServerConfig& c) { return c.log_level; },
                  [](ServerConfig& c, const std::string& t) {
                    return parse_word(t, {"trace", "debug", "info", "warn", "error", "off"}, c.log_level);
                  }},
      GS_INT("--http-threads", "GAITSYNTH_HTTP_THREADS", "threads", 2, 1024, http_threads,
             "HTTP threads kept ready; each open connection holds one, more start on demand up to --max-connections"),
      GS_INT("--max-connections", "GAITSYNTH_MAX_CONNECTIONS", "connections", 4, 100000, max_connections,
             "open connections; beyond it the longest-idle keep-alive one is closed, or the new one answered 503"),
      GS_INT("--max-client-connections", "GAITSYNTH_MAX_CLIENT_CONNECTIONS", "connections", 0, 100000,
             max_client_connections,
             "open connections from one client address; more are answered 503 (0: no limit; raise it behind a proxy)"),
      GS_INT("--max-streams", "GAITSYNTH_MAX_STREAMS", "streams", 0, 1024, max_streams,
             "concurrent /events streams (must be below --http-threads); more get 429"),
      GS_REAL("--stream-timeout", "GAITSYNTH_STREAM_TIMEOUT", "s", 1, 86400, stream_timeout_s,
              "an /events stream is closed after this long (the client reconnects)"),
      GS_REAL("--read-timeout", "GAITSYNTH_READ_TIMEOUT", "s", 0.1, 300, read_timeout_s,
              "a request (line, headers and body) must arrive within this long in total (slow clients are dropped)"),
      GS_REAL("--keep-alive-timeout", "GAITSYNTH_KEEP_ALIVE_TIMEOUT", "s", 0.1, 300, keep_alive_timeout_s,
              "idle keep-alive connections are closed after this long"),
      GS_INT("--max-body", "GAITSYNTH_MAX_BODY", "bytes", 1024, 16777216, max_body_bytes,
             "largest request body; larger ones get 413 before being read"),
      GS_INT("--max-attempts", "GAITSYNTH_MAX_ATTEMPTS", "starts", 1, 100, max_attempts,
             "a job interrupted by a crash (or whose lease expired) is re-queued until it has been started this many times, then failed"),
      ConfigField{"--shutdown", "GAITSYNTH_SHUTDOWN", "", "finish, requeue, cancel",
                  "running jobs on SIGTERM/SIGINT: finish (within --shutdown-grace, then re-queue), requeue, cancel",
                  [](const ServerConfig& c) { return c.shutdown; },
                  [](ServerConfig& c, const std::string& t) {
                    return parse_word(t, {"finish", "requeue", "cancel"}, c.shutdown);
                  }},
      GS_REAL("--shutdown-grace", "GAITSYNTH_SHUTDOWN_GRACE", "s", 0, 3600, shutdown_grace_s,
              "how long `finish` waits for running jobs"),
      GS_INT("--render-threads", "GAITSYNTH_RENDER_THREADS", "threads", 1, 16, render_threads,
             "threads drawing PNG/GIF images (each owns an off-screen GL context)"),
      GS_INT("--cache-bytes", "GAITSYNTH_CACHE_BYTES", "bytes", 0, 17179869184, cache_bytes,
             "memory for computed trajectories, images and finished job documents (LRU)"),
      GS_REAL("--job-deadline-margin", "GAITSYNTH_JOB_DEADLINE_MARGIN", "s", 1, 3600, job_deadline_margin_s,
              "a job still running this long after its time limit is stopped and failed"),
      GS_REAL("--default-time-limit", "GAITSYNTH_DEFAULT_TIME_LIMIT", "s", 0.01, 86400, limits.default_time_limit_s,
              "solver.time_limit_s of a request that gives none, capped by --max-time-limit (per optimization; a sweep runs one per speed)"),
      GS_REAL("--max-time-limit", "GAITSYNTH_MAX_TIME_LIMIT", "s", 0.01, 86400, limits.max_time_limit_s,
              "largest solver.time_limit_s a request may ask for"),
      GS_INT("--max-multistart", "GAITSYNTH_MAX_MULTISTART", "starts", 0, 64, limits.max_multistart,
             "largest solver.multistart a request may ask for"),
      GS_INT("--max-iterations", "GAITSYNTH_MAX_ITERATIONS", "iterations", 1, 10000, limits.max_iterations,
             "largest solver.max_iterations a request may ask for"),
      GS_INT("--max-sweep-speeds", "GAITSYNTH_MAX_SWEEP_SPEEDS", "speeds", 1, 200, limits.max_sweep_speeds,
             "speeds in one sweep"),
      GS_INT("--max-study-cells", "GAITSYNTH_MAX_STUDY_CELLS", "cells", 1, 1000000, limits.max_study_cells,
             "cells (robot variants x speeds, one optimization each) in one study"),
      GS_INT("--max-half-steps", "GAITSYNTH_MAX_HALF_STEPS", "half steps", 1, 100, limits.max_half_steps,
             "half_steps of a trajectory, frame or plot"),
      GS_REAL("--min-dt", "GAITSYNTH_MIN_DT", "s", 0.0001, 0.1, limits.min_dt, "smallest trajectory sampling step dt"),
      GS_INT("--max-samples", "GAITSYNTH_MAX_SAMPLES", "samples", 100, 1000000, limits.max_samples,
             "samples in one trajectory (half steps x samples per half step)"),
      GS_INT("--max-image-size", "GAITSYNTH_MAX_IMAGE_SIZE", "px", 32, 4096, limits.max_image_size,
             "largest width and height of a PNG or GIF"),
      GS_INT("--max-gif-half-steps", "GAITSYNTH_MAX_GIF_HALF_STEPS", "half steps", 1, 100, limits.max_gif_half_steps,
             "half_steps of an animation"),
      GS_INT("--max-simulation-half-steps", "GAITSYNTH_MAX_SIMULATION_HALF_STEPS", "half steps", 1, 200,
             limits.max_simulation_half_steps, "half_steps of one closed-loop simulation"),
      GS_REAL("--max-simulated-time", "GAITSYNTH_MAX_SIMULATED_TIME", "s", 1, 300, limits.max_simulated_time_s,
              "simulated time of one closed-loop simulation (its max_time)"),
  };
  return fields;
}

#undef GS_INT
#undef GS_REAL

std::string check_config(const ServerConfig& c) {
  if (c.workers == 0 && c.store.empty())
    return "--workers: 0 needs --store (with SQLite no other process can run the jobs), got 0";
  if (c.max_streams >= c.http_threads)
    return "--max-streams: must be below --http-threads (" + std::to_string(c.http_threads) +
           ") so that streams cannot take every HTTP thread, got " + std::to_string(c.max_streams);
  if (c.limits.min_dt > c.limits.max_dt)
    return "--min-dt: must not exceed " + io::number_text(c.limits.max_dt) + " s";
  if (c.max_connections < c.http_threads)
    return "--max-connections: must be at least --http-threads (" + std::to_string(c.http_threads) + ")";
  return "";
}

std::string config_table_markdown() {
  std::ostringstream out;
  const ServerConfig defaults;
  out << "| flag | environment | unit | default | range | meaning |\n|---|---|---|---|---|---|\n";
  for (const ConfigField& f : config_fields()) {
    std::string def = f.get(defaults);
    if (f.flag == "--web") def = "source `web/`";
    out << "| `" << f.flag << "` | `" << f.env << "` | " << f.unit << " | " << (def.empty() ? "(none)" : "`" + def + "`")
        << " | " << f.range << " | " << f.description << " |\n";
  }
  return out.str();
}

}  // namespace gaitsynth::server
