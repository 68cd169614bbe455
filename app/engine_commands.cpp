// `gaitsynth robot | evaluate | optimize | sweep` (docs/api.md §3).
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>

#include "app/commands.hpp"
#include "app/json_file.hpp"
#include "engine/io/documents.hpp"
#include "engine/optimizer.hpp"

namespace gaitsynth::app {

namespace {

using io::json;

void write_text(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error("cannot write " + path);
  out << text;
  if (text.empty() || text.back() != '\n') out << '\n';
}

Robot load_robot(const std::string& path) {
  if (path.empty()) return rabbit();
  try {
    return io::robot_from_json(read_json_file(path, "--robot"), rabbit());
  } catch (const io::DocumentError& e) {
    throw CLI::ValidationError("--robot", e.what());
  }
}

struct TrajectoryOptions {
  std::string path;
  int half_steps = 2;
  double dt = 0.005;
};

void add_trajectory_options(CLI::App* cmd, TrajectoryOptions& t) {
  cmd->add_option("--trajectory", t.path, "write the gaitsynth.trajectory/1 document here");
  cmd->add_option("--half-steps", t.half_steps, "half steps in the trajectory")->check(CLI::Range(1, 100));
  cmd->add_option("--dt", t.dt, "sampling step, s")->check(CLI::Range(1e-4, 0.1));
}

std::string summary_line(const OptimizeResult& r, double speed) {
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "speed %.3f m/s  criterion %.6g N^2 m s  step %.4f m  T_ss %.4f s  T_ds %.4f s  feasible %s  (%s, %.2f s)",
                speed, r.criterion, r.parameters[kStepLength], r.ss_duration, r.ds_duration,
                r.feasible ? "yes" : "no", io::status_name(r.status), r.elapsed_s);
  return buf;
}

// Parse FROM:TO:STEP into a list of speeds.
std::vector<double> parse_speed_range(const std::string& text) {
  double from, to, step;
  char c1, c2;
  std::istringstream in(text);
  if (!(in >> from >> c1 >> to >> c2 >> step) || c1 != ':' || c2 != ':' || !in.eof())
    throw CLI::ValidationError("--speeds", "expected FROM:TO:STEP, got " + text);
  if (!(step > 0) || !(to >= from) || !(from > 0) || to > 3)
    throw CLI::ValidationError("--speeds", "need 0 < FROM <= TO <= 3 m/s and STEP > 0");
  if (to - from > 200 * step) throw CLI::ValidationError("--speeds", "at most 200 speeds");
  const std::vector<double> speeds = speed_grid(from, to, step);
  return speeds;
}

}  // namespace

void register_engine_commands(CLI::App& app, Action& action) {
  // robot -----------------------------------------------------------------------------------------
  CLI::App* robot = app.add_subcommand("robot", "print the default robot document (RABBIT)");
  robot->callback([&action] {
    action = [] {
      std::cout << io::robot_to_json(rabbit()).dump(2) << "\n";
      return kExitOk;
    };
  });
  extend_robot_command(robot, action);  // URDF in and out (app/urdf_command.cpp)

  // evaluate --------------------------------------------------------------------------------------
  struct EvaluateArgs {
    std::string params, robot;
    double speed = 0.3;
    bool no_coulomb = false;
    std::string transitions = "paper";
    TrajectoryOptions traj;
  };
  auto ea = std::make_shared<EvaluateArgs>();
  CLI::App* evaluate = app.add_subcommand("evaluate", "criterion and constraints of given gait parameters");
  evaluate->add_option("--params", ea->params, "gaitsynth.parameters/1 document (or a result document)")->required();
  evaluate->add_option("--robot", ea->robot, "robot document (default RABBIT)");
  evaluate->add_option("--speed", ea->speed, "speed of the equality (22), m/s")->check(CLI::Range(0.0, 3.0));
  evaluate->add_flag("--no-coulomb", ea->no_coulomb, "drop Coulomb friction");
  evaluate->add_option("--transitions", ea->transitions, "paper (default) or smooth load transfer (docs/method.md §14)")
      ->check(CLI::IsMember({"paper", "smooth"}));
  add_trajectory_options(evaluate, ea->traj);
  evaluate->callback([ea, &action] {
    action = [ea] {
      const Robot robot = load_robot(ea->robot);
      json doc = read_json_file(ea->params, "--params");
      if (doc.is_object() && doc.value("schema", "") == io::kResultSchema) {
        json p = doc["parameters"];
        p["schema"] = io::kParametersSchema;
        doc = p;
      }
      Parameters p;
      try {
        p = io::parameters_from_json(doc);
      } catch (const io::DocumentError& e) {
        throw CLI::ValidationError("--params", e.what());
      }
      OptimizeRequest request;
      request.speed = ea->speed;
      request.robot = robot;
      request.limits = default_limits();
      request.coulomb_friction = !ea->no_coulomb;
      request.transitions = ea->transitions == "smooth" ? Transitions::kSmooth : Transitions::kPaper;
      const GaitEvaluator ev(robot, request.limits, verification_settings(request));
      Evaluation e = ev.make_evaluation();
      ev.evaluate(p, e);
      std::cout << io::evaluation_to_json(ev, p, e).dump(2) << "\n";
      if (!ea->traj.path.empty())
        write_text(ea->traj.path, io::trajectory_to_json(sample_trajectory(ev, p, ea->traj.half_steps, ea->traj.dt), robot).dump());
      return ev.feasible(e) ? kExitOk : kExitNotFeasible;
    };
  });

  // optimize --------------------------------------------------------------------------------------
  struct OptimizeArgs {
    double speed = 0.3;
    std::string robot, out;
    bool no_coulomb = false;
    std::uint64_t seed = 1;
    int multistart = 0;
    std::string algorithm = "slsqp";
    std::string transitions = "paper";
    TrajectoryOptions traj;
  };
  auto oa = std::make_shared<OptimizeArgs>();
  CLI::App* optimize_cmd = app.add_subcommand("optimize", "find the optimal gait at one speed");
  optimize_cmd->add_option("--speed", oa->speed, "desired average speed, m/s")->required()->check(CLI::Range(0.01, 3.0));
  optimize_cmd->add_option("--robot", oa->robot, "robot document (default RABBIT)");
  optimize_cmd->add_flag("--no-coulomb", oa->no_coulomb, "optimize without Coulomb friction");
  optimize_cmd->add_option("--transitions", oa->transitions, "paper (default) or smooth load transfer (docs/method.md §14)")
      ->check(CLI::IsMember({"paper", "smooth"}));
  optimize_cmd->add_option("--seed", oa->seed, "seed of the random starts");
  optimize_cmd->add_option("--multistart", oa->multistart, "extra random starts")->check(CLI::Range(0, 64));
  optimize_cmd->add_option("--algorithm", oa->algorithm, "slsqp (default) or auglag")
      ->check(CLI::IsMember({"slsqp", "auglag"}));
  optimize_cmd->add_option("--out", oa->out, "write the gaitsynth.result/1 document here");
  add_trajectory_options(optimize_cmd, oa->traj);
  optimize_cmd->callback([oa, &action] {
    action = [oa] {
      OptimizeRequest request;
      request.speed = oa->speed;
      request.robot = load_robot(oa->robot);
      request.limits = default_limits();
      request.coulomb_friction = !oa->no_coulomb;
      request.transitions = oa->transitions == "smooth" ? Transitions::kSmooth : Transitions::kPaper;
      request.solver.seed = oa->seed;
      request.solver.multistart = oa->multistart;
      request.solver.algorithm = io::parse_algorithm(oa->algorithm).value_or(Algorithm::kSlsqp);
      const OptimizeResult r = optimize(request);
      std::cout << summary_line(r, request.speed) << "\n";
      if (!oa->out.empty()) write_text(oa->out, io::result_to_json(request, r).dump(2));
      if (!oa->traj.path.empty() && r.defined) {
        io::StoredGait g{request, r};
        write_text(oa->traj.path, io::trajectory_to_json(io::trajectory_of(g, oa->traj.half_steps, oa->traj.dt), request.robot).dump());
      }
      return r.feasible ? kExitOk : kExitNotFeasible;
    };
  });

  // sweep -----------------------------------------------------------------------------------------
  struct SweepArgs {
    std::string speeds, out, robot, algorithm = "slsqp";
    bool no_coulomb = false;
  };
  auto sa = std::make_shared<SweepArgs>();
  CLI::App* sweep_cmd = app.add_subcommand("sweep", "optimal gaits over a range of speeds (C_Γ vs speed)");
  sweep_cmd->add_option("--speeds", sa->speeds, "FROM:TO:STEP in m/s")->required();
  sweep_cmd->add_option("--robot", sa->robot, "robot document (default RABBIT)");
  sweep_cmd->add_flag("--no-coulomb", sa->no_coulomb, "optimize without Coulomb friction");
  sweep_cmd->add_option("--out", sa->out, "write the gaitsynth.sweep/1 document here");
  sweep_cmd->add_option("--algorithm", sa->algorithm, "slsqp (default) or auglag")
      ->check(CLI::IsMember({"slsqp", "auglag"}));
  sweep_cmd->callback([sa, &action] {
    const std::vector<double> speeds = parse_speed_range(sa->speeds);
    action = [sa, speeds] {
      OptimizeRequest base;
      base.robot = load_robot(sa->robot);
      base.limits = default_limits();
      base.coulomb_friction = !sa->no_coulomb;
      base.solver.algorithm = io::parse_algorithm(sa->algorithm).value_or(Algorithm::kSlsqp);
      const std::vector<OptimizeResult> results = sweep(base, speeds);
      std::vector<json> docs;
      bool all = true;
      for (size_t i = 0; i < results.size(); ++i) {
        OptimizeRequest r = base;
        r.speed = speeds[i];
        std::cout << summary_line(results[i], speeds[i]) << "\n";
        docs.push_back(io::result_to_json(r, results[i]));
        all = all && results[i].feasible;
      }
      if (!sa->out.empty()) write_text(sa->out, io::sweep_to_json(base.coulomb_friction, docs).dump(2));
      return all ? kExitOk : kExitNotFeasible;
    };
  });
}

}  // namespace gaitsynth::app
