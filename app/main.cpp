#include <exception>
#include <iostream>

#include "app/commands.hpp"

int main(int argc, char** argv) {
  using namespace gaitsynth::app;
  CLI::App app{"gaitsynth: optimal impactless walking gaits for a five-link planar biped"};
  app.require_subcommand(1);
  Action action;
  register_engine_commands(app, action);
  register_study_command(app, action);
#ifdef GAITSYNTH_HAS_RENDER
  register_render_command(app, action);
#endif
#ifdef GAITSYNTH_SERVICE_FORWARD
  // the small binary (docs/architecture.md §1): these run gaitsynth-service
  register_service_commands(app, action, argv);
#else
  register_sim_commands(app, action);
#ifdef GAITSYNTH_HAS_SERVER
  register_serve_command(app, action);
  register_worker_command(app, action);
#endif
#endif
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    // One line naming the argument, exit code 2 (docs/api.md §3).
    std::cerr << "gaitsynth: " << e.what() << "\n";
    return kExitUsage;
  }
  try {
    return action ? action() : kExitUsage;
  } catch (const std::exception& e) {
    std::cerr << "gaitsynth: " << e.what() << "\n";
    return kExitUsage;
  }
}
