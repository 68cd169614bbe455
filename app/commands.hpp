// Each `gaitsynth` subcommand registers itself on the CLI11 app from its own file.
#pragma once

#include <CLI/CLI.hpp>

namespace gaitsynth::app {

// Exit codes shared by every subcommand (docs/api.md §3).
constexpr int kExitOk = 0;
constexpr int kExitNotFeasible = 1;
constexpr int kExitUsage = 2;

// What `--help` says of the service binary's commands, the same from both binaries.
inline constexpr const char* kServeSummary = "run the HTTP job service (docs/api.md §4); see server/README.md";
inline constexpr const char* kWorkerSummary =
    "take jobs from a shared PostgreSQL queue and run them (docs/scale-out.md)";
inline constexpr const char* kSimulateSummary = "closed-loop MuJoCo simulation of a gait (exit 0 walks, 1 falls)";
inline constexpr const char* kExportSummary = "the gait as virtual constraints, or the robot as MuJoCo MJCF";

// A subcommand's action; it returns the process exit code.
using Action = std::function<int()>;

void register_engine_commands(CLI::App& app, Action& action);   // robot, evaluate, optimize, sweep
void extend_robot_command(CLI::App* robot, Action& action);     // robot --from-urdf, --urdf
void register_sim_commands(CLI::App& app, Action& action);      // simulate, export
void register_study_command(CLI::App& app, Action& action);     // study
#ifdef GAITSYNTH_HAS_RENDER
void register_render_command(CLI::App& app, Action& action);    // render
#endif
// The small binary's stand-ins for serve, worker, simulate and export: they run gaitsynth-service.
void register_service_commands(CLI::App& app, Action& action, char** argv);
#ifdef GAITSYNTH_HAS_SERVER
void register_serve_command(CLI::App& app, Action& action);     // serve
void register_worker_command(CLI::App& app, Action& action);    // worker
#endif

}  // namespace gaitsynth::app
