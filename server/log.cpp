#include "server/log.hpp"

#include <memory>

#include <spdlog/pattern_formatter.h>
#include <spdlog/sinks/stdout_sinks.h>

namespace gaitsynth::server {

void setup_logging(const std::string& level) {
  auto logger = spdlog::get("gaitsynth");
  if (!logger) logger = spdlog::stderr_logger_mt("gaitsynth");
  // The message is the rest of a JSON object, so every line parses as JSON.
  logger->set_formatter(std::make_unique<spdlog::pattern_formatter>(
      R"({"ts":"%Y-%m-%dT%H:%M:%S.%eZ","level":"%l",%v)", spdlog::pattern_time_type::utc));
  logger->set_level(spdlog::level::from_str(level));
  logger->flush_on(spdlog::level::info);
  spdlog::set_default_logger(logger);
}

void log_event(spdlog::level::level_enum level, const char* event, nlohmann::json fields) {
  if (!spdlog::should_log(level)) return;
  nlohmann::ordered_json line;  // "event" first, then the fields
  line["event"] = event;
  for (auto it = fields.begin(); it != fields.end(); ++it) line[it.key()] = it.value();
  std::string text = line.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  spdlog::log(level, "{}", std::string_view(text).substr(1));  // drop the leading '{'
}

}  // namespace gaitsynth::server
