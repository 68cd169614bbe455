// Reading a JSON document named by a command-line option: errors name the option (exit code 2).
#pragma once

#include <fstream>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

namespace gaitsynth::app {

inline nlohmann::json read_json_file(const std::string& path, const std::string& option) {
  std::ifstream in(path);
  if (!in) throw CLI::ValidationError(option, "cannot open " + path);
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::parse_error& e) {
    throw CLI::ValidationError(option, path + " is not valid JSON: " + e.what());
  }
}

}  // namespace gaitsynth::app
