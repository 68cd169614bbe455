// `gaitsynth serve` (docs/api.md §3): every option comes from the server's one table of settings
// (server/config.cpp), each also readable from its environment variable; the command line wins.
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "app/commands.hpp"
#include "server/config.hpp"
#include "server/service.hpp"

namespace gaitsynth::app {

void register_serve_command(CLI::App& app, Action& action) {
  struct Option {
    const server::ConfigField* field;
    std::string value;
    CLI::Option* cli = nullptr;
  };
  auto options = std::make_shared<std::vector<Option>>();
  for (const server::ConfigField& f : server::config_fields()) options->push_back({&f, "", nullptr});

  CLI::App* serve = app.add_subcommand("serve", kServeSummary);
  const server::ServerConfig defaults;
  for (Option& o : *options) {
    std::string help = o.field->description;
    if (!o.field->unit.empty()) help += " [" + o.field->unit + "]";
    const std::string def = o.field->get(defaults);
    if (!def.empty()) help += " (default " + def + ")";
    o.cli = serve->add_option(o.field->flag, o.value, help)
                ->envname(o.field->env)
                ->type_name(o.field->range)
                ->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);  // a later flag overrides
  }
  serve->callback([options, &action] {
    server::ServerConfig config;
    for (const Option& o : *options) {
      if (o.cli->count() == 0) continue;
      const std::string error = o.field->set(config, o.value);
      if (!error.empty()) throw CLI::ValidationError(o.field->flag, error + " (or " + o.field->env + ")");
    }
    const std::string error = server::check_config(config);
    if (!error.empty()) throw CLI::ValidationError("serve", error);
    action = [config] {
      try {
        return server::run_service(config);
      } catch (const std::exception& e) {
        std::cerr << "gaitsynth serve: " << e.what() << "\n";
        return 1;
      }
    };
  });
}

}  // namespace gaitsynth::app
