// `gaitsynth simulate` (closed-loop MuJoCo simulation of a stored gait) and
// `gaitsynth export --virtual-constraints | --mjcf` (the gait as a controller reads it, the robot as MJCF).
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>

#include "app/commands.hpp"
#include "app/json_file.hpp"
#include "engine/io/documents.hpp"
#include "engine/io/virtual_constraints_io.hpp"
#include "sim/mjcf.hpp"
#include "sim/simulation_io.hpp"
#ifdef GAITSYNTH_HAS_RENDER
#include "render/sim_render.hpp"
#endif


namespace gaitsynth::app {

namespace {

using io::json;

void write_out(const std::string& path, const std::string& text) {
  if (path.empty() || path == "-") {
    std::cout << text << "\n";
    return;
  }
  std::ofstream out(path);
  if (!out) throw CLI::ValidationError("--out", "cannot write " + path);
  out << text << "\n";
}

io::StoredGait load_result(const std::string& path) {
  try {
    return io::result_from_json(read_json_file(path, "--result"));
  } catch (const io::DocumentError& e) {
    throw CLI::ValidationError("--result", e.what());
  } catch (const nlohmann::json::exception& e) {
    throw CLI::ValidationError("--result", std::string("not a gaitsynth.result/1 document: ") + e.what());
  }
}

// IMPULSE@TIME, e.g. 40@2.0
sim::Push parse_push(const std::string& text) {
  double impulse = 0, time = 0;
  char at = 0;
  std::istringstream in(text);
  if (!(in >> impulse >> at >> time) || at != '@' || !in.eof())
    throw CLI::ValidationError("--push", "expected IMPULSE@TIME (N s @ s), e.g. 40@2.0, got " + text);
  return {impulse, time};
}

}  // namespace

void register_sim_commands(CLI::App& app, Action& action) {
  struct SimulateArgs {
    std::string result, out, gif, plots, settings;
    int half_steps = 20;
    std::vector<std::string> pushes;
    double torso_mass_add = 0, mass_scale = 1, friction = -1, slope = 0, alpha_dot_error = 0;
    double kp = -1, kd = -1;
  };
  auto a = std::make_shared<SimulateArgs>();
  CLI::App* cmd = app.add_subcommand("simulate", kSimulateSummary);
  cmd->add_option("--result", a->result, "gaitsynth.result/1 document")->required();
  cmd->add_option("--half-steps", a->half_steps, "half steps to walk")->check(CLI::Range(1, 200));
  cmd->add_option("--push", a->pushes, "horizontal push at the hip, IMPULSE@TIME in N s @ s (repeatable)");
  cmd->add_option("--torso-mass-add", a->torso_mass_add, "kg added at the torso's centre of mass")->check(CLI::Range(0.0, 100.0));
  cmd->add_option("--mass-scale", a->mass_scale, "every link's mass and inertia times this")->check(CLI::Range(0.1, 10.0));
  cmd->add_option("--friction", a->friction, "ground friction coefficient (default: the limits')")->check(CLI::Range(0.01, 10.0));
  cmd->add_option("--slope", a->slope, "ground slope, rad, positive uphill")->check(CLI::Range(-0.3, 0.3));
  cmd->add_option("--alpha-dot-error", a->alpha_dot_error, "error added to the initial α̇, rad/s")->check(CLI::Range(-5.0, 5.0));
  cmd->add_option("--kp", a->kp, "joint PD stiffness, N m/rad (both phases)")->check(CLI::Range(0.0, 1e5));
  cmd->add_option("--kd", a->kd, "joint PD damping, N m s/rad (both phases)")->check(CLI::Range(0.0, 1e4));
  cmd->add_option("--settings", a->settings, "JSON file of simulation settings (docs/simulation.md); flags override it");
  cmd->add_option("--out", a->out, "write the gaitsynth.simulation/1 document here");
#ifdef GAITSYNTH_HAS_RENDER
  cmd->add_option("--gif", a->gif, "write an animation of the simulated walk, the planned figure ghosted");
  cmd->add_option("--plots", a->plots, "write tracking.png and limit-cycle.png into this directory");
#endif
  cmd->callback([a, &action] {
    sim::SimulationSettings s;
    if (!a->settings.empty()) {
      try {
        s = sim::settings_from_json(read_json_file(a->settings, "--settings"), s, "settings");
      } catch (const io::DocumentError& e) {
        throw CLI::ValidationError("--settings", e.what());
      }
    }
    s.half_steps = a->half_steps;
    for (const std::string& p : a->pushes) s.pushes.push_back(parse_push(p));
    if (a->torso_mass_add > 0) s.plant.torso_mass_add = a->torso_mass_add;
    if (a->mass_scale != 1) s.plant.mass_scale.fill(a->mass_scale);
    if (a->friction > 0) s.plant.friction_coefficient = a->friction;
    if (a->slope != 0) s.plant.slope = a->slope;
    if (a->alpha_dot_error != 0) s.initial_alpha_dot_error = a->alpha_dot_error;
    if (a->kp >= 0) s.ss_gains.kp = s.ds_gains.kp = a->kp;
    if (a->kd >= 0) s.ss_gains.kd = s.ds_gains.kd = a->kd;
    // the walk must fit in the time limit: a generous multiple of the plan's duration
    s.max_time = std::min(300.0, std::max(s.max_time, 4.0 * s.half_steps));
    for (const sim::Push& p : s.pushes)
      if (p.time > s.max_time || p.time < 0) throw CLI::ValidationError("--push", "time must be in [0, max_time]");
    try {
      sim::validate(s);
    } catch (const io::DocumentError& e) {
      throw CLI::ValidationError("--settings", e.what());
    }
    action = [a, s] {
      const io::StoredGait gait = load_result(a->result);
      const sim::SimulationReport r = sim::simulate(gait, s);
      const json doc = sim::report_to_json(r, s);
      std::cout << doc["verdict"].get<std::string>() << "  (speed " << r.average_speed << " m/s, plan "
                << r.planned_speed << "; peak torque " << r.peak_torque << " N m; saturated "
                << 100 * r.saturated_share << " %)\n";
      if (!a->out.empty()) write_out(a->out, doc.dump());
#ifdef GAITSYNTH_HAS_RENDER
      if (!a->plots.empty()) {
        const json planned = io::trajectory_to_json(
            io::trajectory_of(gait, std::max(1, r.half_steps_completed + 1), 0.01), gait.request.robot);
        for (const std::string& name : render::simulation_plot_names()) {
          const std::vector<std::uint8_t> png = render::render_simulation_plot_png(name, doc, planned);
          const std::string path = a->plots + "/" + name + ".png";
          std::ofstream out(path, std::ios::binary);
          if (!out) throw CLI::ValidationError("--plots", "cannot write " + path);
          out.write(reinterpret_cast<const char*>(png.data()), static_cast<std::streamsize>(png.size()));
        }
      }
      if (!a->gif.empty()) {
        const json planned = io::trajectory_to_json(
            io::trajectory_of(gait, std::max(1, r.half_steps_completed + 1), 0.01), gait.request.robot);
        const std::vector<std::uint8_t> bytes = render::render_simulation_gif(doc, planned);
        std::ofstream out(a->gif, std::ios::binary);
        if (!out) throw CLI::ValidationError("--gif", "cannot write " + a->gif);
        out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
      }
#endif
      return r.walked ? kExitOk : kExitNotFeasible;
    };
  });

  struct ExportArgs {
    std::string result, robot, out;
    bool virtual_constraints = false, mjcf = false;
  };
  auto e = std::make_shared<ExportArgs>();
  CLI::App* ex = app.add_subcommand("export", kExportSummary);
  ex->add_flag("--virtual-constraints", e->virtual_constraints, "gaitsynth.virtual_constraints/1 of --result");
  ex->add_flag("--mjcf", e->mjcf, "the MJCF model of --robot (default RABBIT) or of --result's robot");
  ex->add_option("--result", e->result, "gaitsynth.result/1 document");
  ex->add_option("--robot", e->robot, "robot document (with --mjcf)");
  ex->add_option("--out", e->out, "write here (default: standard output)");
  ex->callback([e, &action] {
    if (e->virtual_constraints == e->mjcf)
      throw CLI::ValidationError("export", "give exactly one of --virtual-constraints and --mjcf");
    if (e->virtual_constraints && e->result.empty())
      throw CLI::ValidationError("--result", "--virtual-constraints needs --result");
    action = [e] {
      if (e->virtual_constraints) {
        const io::StoredGait gait = load_result(e->result);
        if (!gait.result.defined && !gait.result.feasible)
          throw CLI::ValidationError("--result", "the result holds no computable gait");
        write_out(e->out, io::virtual_constraints_to_json(io::virtual_constraints_of(gait)).dump(2));
      } else {
        Robot robot = rabbit();
        Limits limits = default_limits();
        if (!e->result.empty()) {
          const io::StoredGait gait = load_result(e->result);
          robot = gait.request.robot;
          limits = gait.request.limits;
        } else if (!e->robot.empty()) {
          try {
            robot = io::robot_from_json(read_json_file(e->robot, "--robot"), rabbit());
          } catch (const io::DocumentError& err) {
            throw CLI::ValidationError("--robot", err.what());
          }
        }
        write_out(e->out, sim::robot_mjcf(robot, limits));
      }
      return kExitOk;
    };
  });
}

}  // namespace gaitsynth::app
