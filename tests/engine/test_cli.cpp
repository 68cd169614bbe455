// The `gaitsynth` binary as a user runs it (docs/api.md §3): robot, evaluate, optimize; bad arguments
// give exit code 2 and one line naming the argument.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "engine/io/documents.hpp"
#include "tests/engine/test_support.hpp"
#include "tests/support/cli_runner.hpp"

namespace gaitsynth::test {
namespace {

namespace fs = std::filesystem;
using io::json;
using ::testing::HasSubstr;

class Cli : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(fs::exists(GAITSYNTH_BINARY)) << GAITSYNTH_BINARY;
    const GaitEvaluator ev(rabbit(), default_limits(), EvaluationSettings{});
    write("guess.json", io::parameters_to_json(initial_guess(ev, 0.3)).dump(2));
  }
  void write(const std::string& name, const std::string& text) const { sandbox_.write(name, text); }
  std::string path(const std::string& name) const { return sandbox_.path(name); }
  json read_json(const std::string& name) const { return json::parse(sandbox_.read_text(name)); }
  CommandRun run(const std::string& args) const { return sandbox_.run(GAITSYNTH_BINARY, args); }
  // exit code 2, a single line on stderr naming `argument`
  void expect_usage_error(const std::string& args, const std::string& argument, const std::string& also = "") const {
    SCOPED_TRACE(args);
    const CommandRun r = run(args);
    EXPECT_EQ(r.code, 2) << r.err;
    EXPECT_THAT(r.err, HasSubstr(argument));
    if (!also.empty()) {
      EXPECT_THAT(r.err, HasSubstr(also));
    }
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_TRUE(r.out.empty()) << r.out;
  }

  CliSandbox sandbox_{"engine_cli"};
};

TEST_F(Cli, RobotPrintsTheDefaultRobotDocument) {
  const CommandRun r = run("robot");
  ASSERT_EQ(r.code, 0) << r.err;
  const json doc = json::parse(r.out);
  EXPECT_EQ(doc["schema"], "gaitsynth.robot/1");
  EXPECT_EQ(doc["name"], "rabbit");
  // the docs/method.md §3 table
  EXPECT_DOUBLE_EQ(doc["gravity"].get<double>(), 9.81);
  EXPECT_DOUBLE_EQ(doc["links"]["torso"]["length"].get<double>(), 0.625);
  EXPECT_DOUBLE_EQ(doc["links"]["torso"]["mass"].get<double>(), 12.0);
  EXPECT_DOUBLE_EQ(doc["links"]["torso"]["com"].get<double>(), 0.24);
  EXPECT_DOUBLE_EQ(doc["links"]["torso"]["inertia"].get<double>(), 1.33);
  EXPECT_DOUBLE_EQ(doc["links"]["femur"]["length"].get<double>(), 0.4);
  EXPECT_DOUBLE_EQ(doc["links"]["femur"]["mass"].get<double>(), 6.8);
  EXPECT_DOUBLE_EQ(doc["links"]["femur"]["com"].get<double>(), 0.11);
  EXPECT_DOUBLE_EQ(doc["links"]["femur"]["inertia"].get<double>(), 0.47);
  EXPECT_DOUBLE_EQ(doc["links"]["tibia"]["length"].get<double>(), 0.4);
  EXPECT_DOUBLE_EQ(doc["links"]["tibia"]["mass"].get<double>(), 3.2);
  EXPECT_DOUBLE_EQ(doc["links"]["tibia"]["com"].get<double>(), 0.24);
  EXPECT_DOUBLE_EQ(doc["links"]["tibia"]["inertia"].get<double>(), 0.20);
  EXPECT_DOUBLE_EQ(doc["rotor_inertia"].get<double>(), 0.83);
  EXPECT_DOUBLE_EQ(doc["friction"]["coulomb"]["hip"].get<double>(), 3.0);
  EXPECT_DOUBLE_EQ(doc["friction"]["coulomb"]["knee"].get<double>(), 3.0);
  EXPECT_DOUBLE_EQ(doc["friction"]["viscous"]["hip"].get<double>(), 2.0);
  EXPECT_DOUBLE_EQ(doc["friction"]["viscous"]["knee"].get<double>(), 2.0);
  // and it is a valid robot document
  EXPECT_NO_THROW(io::robot_from_json(doc, Robot{}));
}

TEST_F(Cli, EvaluatePrintsCriterionAndConstraints) {
  const CommandRun r = run("evaluate --params " + path("guess.json"));
  EXPECT_EQ(r.code, 1) << "the initial guess is defined but not feasible: " << r.err;
  const json doc = json::parse(r.out);
  EXPECT_EQ(doc["schema"], "gaitsynth.evaluation/1");
  EXPECT_TRUE(doc["defined"].get<bool>());
  EXPECT_FALSE(doc["feasible"].get<bool>());
  EXPECT_GT(doc["criterion"].get<double>(), 0);
  const GaitEvaluator ev(rabbit(), default_limits(), EvaluationSettings{});
  ASSERT_EQ(doc["constraints"].size(), ev.layout().groups.size());
  for (size_t i = 0; i < ev.layout().groups.size(); ++i) {
    const json& c = doc["constraints"][i];
    EXPECT_EQ(c["name"], ev.layout().groups[i].name);
    EXPECT_EQ(c["level"], ev.layout().groups[i].level);
    EXPECT_TRUE(c["value"].is_number());
    EXPECT_EQ(c["satisfied"].get<bool>(), c["value"].get<double>() <= io::kConstraintTolerance);
  }
}

TEST_F(Cli, EvaluateOfTheOptimumIsFeasibleWithTheOptimizersCriterion) {
  const OptimizeResult& opt = feasible_optimum();
  ASSERT_TRUE(opt.feasible);
  write("optimum.json", io::parameters_to_json(opt.parameters).dump());
  const CommandRun r = run("evaluate --params " + path("optimum.json") + " --trajectory " + path("traj.json") +
                    " --half-steps 3 --dt 0.01");
  ASSERT_EQ(r.code, 0) << r.err;
  const json doc = json::parse(r.out);
  EXPECT_TRUE(doc["feasible"].get<bool>());
  EXPECT_NEAR(doc["criterion"].get<double>(), opt.criterion, 1e-9 * opt.criterion);
  EXPECT_NEAR(doc["single_support_duration"].get<double>(), opt.ss_duration, 1e-12);
  const json traj = read_json("traj.json");
  EXPECT_EQ(traj["schema"], "gaitsynth.trajectory/1");
  EXPECT_EQ(traj["half_steps"], 3);
  EXPECT_EQ(traj["samples"].back()["support"], "double");
}

TEST_F(Cli, BadArgumentsExitWithCode2AndNameTheArgument) {
  write("not_json.json", "{ this is not json");
  json unknown = io::parameters_to_json(Parameters::Zero());
  unknown["bogus"] = 1;
  write("unknown.json", unknown.dump());
  json robot = io::robot_to_json(rabbit());
  robot["links"]["tibia"]["com"] = 0.5;
  write("robot.json", robot.dump());

  expect_usage_error("optimize", "--speed");
  expect_usage_error("optimize --speed fast", "--speed");
  expect_usage_error("optimize --speed 7", "--speed");
  expect_usage_error("optimize --speed 0.3 --transitions soft", "--transitions");
  expect_usage_error("optimize --speed 0.3 --half-steps 0", "--half-steps");
  expect_usage_error("evaluate", "--params");
  expect_usage_error("evaluate --params " + path("missing.json"), "--params");
  expect_usage_error("evaluate --params " + path("not_json.json"), "--params");
  expect_usage_error("evaluate --params " + path("unknown.json"), "--params", "parameters.bogus");
  expect_usage_error("evaluate --params " + path("guess.json") + " --robot " + path("robot.json"), "--robot",
                     "links.tibia.com");
  expect_usage_error("evaluate --params " + path("guess.json") + " --dt 0", "--dt");
  expect_usage_error("sweep --speeds 0.3", "--speeds");
  expect_usage_error("robot --frobnicate", "--frobnicate");
}

TEST_F(Cli, OptimizeWritesValidResultAndTrajectoryDocuments) {
  const CommandRun r = run("optimize --speed 0.3 --out " + path("result.json") + " --trajectory " + path("traj.json"));
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_THAT(r.out, HasSubstr("feasible yes"));
  const json result = read_json("result.json");
  EXPECT_EQ(result["schema"], "gaitsynth.result/1");
  const io::StoredGait gait = io::result_from_json(result);
  EXPECT_TRUE(gait.result.feasible);
  EXPECT_DOUBLE_EQ(gait.request.speed, 0.3);
  EXPECT_GT(gait.result.criterion, 0);
  for (const json& c : result["constraints"]) EXPECT_TRUE(c["satisfied"].get<bool>()) << c.dump();
  // the same gait as the library's optimize() (deterministic)
  EXPECT_NEAR(gait.result.criterion, feasible_optimum().criterion, 1e-6 * feasible_optimum().criterion);

  const json traj = read_json("traj.json");
  EXPECT_EQ(traj["schema"], "gaitsynth.trajectory/1");
  EXPECT_EQ(traj["half_steps"], 2);  // the default
  EXPECT_NEAR(traj["step_length"].get<double>(), gait.result.parameters[kStepLength], 1e-12);
  EXPECT_GT(traj["samples"].size(), 100u);
  // and the result re-samples to the same trajectory
  const Trajectory again = io::trajectory_of(gait, 2, 0.005);
  EXPECT_EQ(traj["samples"].size(), again.samples.size());
  // and evaluate accepts the result document itself
  const CommandRun e = run("evaluate --params " + path("result.json"));
  EXPECT_EQ(e.code, 0) << e.err;
}

}  // namespace
}  // namespace gaitsynth::test

namespace gaitsynth::test {
namespace {
TEST_F(Cli, OptimizeWithSmoothTransitionsWritesTheOptionIntoTheResult) {
  const CommandRun r = run("optimize --speed 0.3 --transitions smooth --out " + path("smooth.json"));
  EXPECT_EQ(r.code, 0) << r.err;
  const json doc = read_json("smooth.json");
  EXPECT_EQ(doc["transitions"], "smooth");
  EXPECT_TRUE(doc["feasible"].get<bool>());
  // the evaluation of the same parameters in the same mode agrees with the optimizer
  const CommandRun e = run("evaluate --params " + path("smooth.json") + " --transitions smooth");
  EXPECT_EQ(e.code, 0) << e.err;
  EXPECT_NEAR(json::parse(e.out)["criterion"].get<double>(), doc["criterion"].get<double>(), 1e-9 * doc["criterion"].get<double>());
}
}  // namespace
}  // namespace gaitsynth::test
