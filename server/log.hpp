// Structured logs: one JSON object per line on stderr, {"ts", "level", "event", ...fields}, through
// spdlog. One line per HTTP request ("http_request") and per job transition ("job").
#pragma once

#include <string>

#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

namespace gaitsynth::server {

// Installs the JSON-lines logger on stderr at `level` (trace|debug|info|warn|error|off).
void setup_logging(const std::string& level);

// Logs `fields` (an object) with "event": event at `level`.
void log_event(spdlog::level::level_enum level, const char* event, nlohmann::json fields = nlohmann::json::object());

}  // namespace gaitsynth::server
