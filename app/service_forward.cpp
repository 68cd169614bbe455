// The commands of the service binary, as the small `gaitsynth` binary offers them: `serve`,
// `worker`, `simulate` and `export` need the HTTP server, PostgreSQL's client and MuJoCo, whose
// shared libraries take two thirds of a process's start (docs/architecture.md §1). The small binary
// does not link them; these subcommands hand the whole command line, unchanged, to
// `gaitsynth-service` next to it (or GAITSYNTH_SERVICE_BINARY), which replaces this process.
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <string>

#include "app/commands.hpp"

namespace gaitsynth::app {

namespace {

std::string service_binary() {
  if (const char* path = std::getenv("GAITSYNTH_SERVICE_BINARY"); path && *path) return path;
  std::error_code error;
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", error);
  if (error) return "gaitsynth-service";  // found on PATH by execvp
  return (self.parent_path() / "gaitsynth-service").string();
}

}  // namespace

void register_service_commands(CLI::App& app, Action& action, char** argv) {
  const char* commands[][2] = {
      {"serve", kServeSummary}, {"worker", kWorkerSummary}, {"simulate", kSimulateSummary}, {"export", kExportSummary}};
  for (const auto& [name, description] : commands) {
    CLI::App* cmd = app.add_subcommand(name, std::string(description) + " [gaitsynth-service]");
    cmd->set_help_flag();  // `--help` goes to the service binary, which knows the options
    cmd->prefix_command();
    cmd->allow_extras();
    cmd->callback([&action, argv] {
      action = [argv]() -> int {
        const std::string binary = service_binary();
        execvp(binary.c_str(), argv);  // argv[0] stays "gaitsynth": usage lines read as the user typed
        std::cerr << "gaitsynth: cannot run " << binary << ": " << std::strerror(errno)
                  << " (it carries serve, worker, simulate and export; build it with scripts/build.sh,"
                     " or set GAITSYNTH_SERVICE_BINARY)\n";
        return kExitUsage;
      };
    });
  }
}

}  // namespace gaitsynth::app
