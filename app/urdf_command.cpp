// `gaitsynth robot --from-urdf F.urdf [--tibia-length L] [--torso-length L]` and
// `gaitsynth robot --urdf [--robot R.json] [--limits L.json] [--out F.urdf]` (docs/urdf.md): the
// URDF import and export of engine/io/urdf.hpp on the `robot` subcommand.
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>

#include "app/commands.hpp"
#include "app/json_file.hpp"
#include "engine/io/urdf.hpp"

namespace gaitsynth::app {

namespace {

std::string read_text_file(const std::string& path, const std::string& option) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw CLI::ValidationError(option, "cannot open " + path);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

struct RobotArgs {
  std::string from_urdf, robot, limits, out;
  bool urdf = false;
  double tibia_length = 0, torso_length = 0;
};

}  // namespace

void extend_robot_command(CLI::App* robot, Action& action) {
  auto args = std::make_shared<RobotArgs>();
  robot->description("print the default robot document (RABBIT), read one from a URDF, or write one as URDF");
  CLI::Option* from = robot->add_option("--from-urdf", args->from_urdf,
                                        "read this URDF: prints {robot, limits?, report}");
  CLI::Option* tibia = robot->add_option("--tibia-length", args->tibia_length,
                                         "shin length, m, when the URDF's shins end in no foot frame")
                           ->check(CLI::Range(0.01, 10.0));
  CLI::Option* torso = robot->add_option("--torso-length", args->torso_length,
                                         "torso length, m, when the URDF's torso has no geometry")
                           ->check(CLI::Range(0.01, 10.0));
  tibia->needs(from);
  torso->needs(from);
  CLI::Option* urdf = robot->add_flag("--urdf", args->urdf, "write the robot as a URDF instead of JSON");
  CLI::Option* robot_file = robot->add_option("--robot", args->robot, "robot document to write (default RABBIT)");
  CLI::Option* limits_file = robot->add_option("--limits", args->limits, "limits document to write (default limits)");
  robot->add_option("--out", args->out, "write here instead of the standard output");
  urdf->excludes(from);
  robot_file->needs(urdf);
  limits_file->needs(urdf);
  robot->callback([args, tibia, torso, &action] {
    const bool has_tibia = tibia->count() > 0, has_torso = torso->count() > 0;
    action = [args, has_tibia, has_torso] {
      std::string text;
      if (!args->from_urdf.empty()) {
        io::UrdfImportOptions options;
        if (has_tibia) options.tibia_length = args->tibia_length;
        if (has_torso) options.torso_length = args->torso_length;
        try {
          text = io::urdf_import_to_json(io::import_urdf(read_text_file(args->from_urdf, "--from-urdf"), options))
                     .dump(2);
        } catch (const io::DocumentError& e) {
          throw CLI::ValidationError("--from-urdf", args->from_urdf + ": " + e.what());
        }
      } else if (args->urdf) {
        Robot r = rabbit();
        Limits l = default_limits();
        try {
          if (!args->robot.empty()) r = io::robot_from_json(read_json_file(args->robot, "--robot"), rabbit());
        } catch (const io::DocumentError& e) {
          throw CLI::ValidationError("--robot", e.what());
        }
        try {
          if (!args->limits.empty()) l = io::limits_from_json(read_json_file(args->limits, "--limits"), default_limits());
        } catch (const io::DocumentError& e) {
          throw CLI::ValidationError("--limits", e.what());
        }
        text = io::export_urdf(r, l);
      } else {
        text = io::robot_to_json(rabbit()).dump(2);
      }
      if (args->out.empty()) {
        std::cout << text << (text.empty() || text.back() != '\n' ? "\n" : "");
      } else {
        std::ofstream out(args->out);
        if (!out) throw CLI::ValidationError("--out", "cannot write " + args->out);
        out << text << (text.empty() || text.back() != '\n' ? "\n" : "");
      }
      return kExitOk;
    };
  });
}

}  // namespace gaitsynth::app
