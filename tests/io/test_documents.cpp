// The JSON documents (docs/api.md §1): every parser round-trips what its writer wrote, and every bad
// input is a DocumentError whose path() names the offending field.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <set>
#include <sstream>

#include "engine/initial_guess.hpp"
#include "engine/io/documents.hpp"
#include "engine/io/trajectory_text.hpp"

namespace gaitsynth::io {
namespace {

using ::testing::HasSubstr;

// The error a parse must raise: a DocumentError naming `path` (and mentioning it in what()).
template <class F>
void expect_error(F&& parse, const std::string& path, const std::string& hint = "") {
  try {
    parse();
    ADD_FAILURE() << "no DocumentError for " << path;
  } catch (const DocumentError& e) {
    EXPECT_EQ(e.path(), path) << e.what();
    EXPECT_THAT(e.what(), HasSubstr(path));
    if (!hint.empty()) {
      EXPECT_THAT(e.what(), HasSubstr(hint));
    }
  }
}

Robot distinct_robot() {  // every field different from RABBIT's
  Robot r;
  r.name = "tall";
  r.gravity = 9.7;
  r.torso = {0.7, 13.0, 0.25, 1.4};
  r.femur = {0.45, 7.0, 0.12, 0.5};
  r.tibia = {0.42, 3.3, 0.22, 0.21};
  r.rotor_inertia = 0.5;
  r.coulomb = {2.5, 3.5};
  r.viscous = {1.5, 2.5};
  return r;
}

void expect_same(const Robot& a, const Robot& b) {
  EXPECT_EQ(a.name, b.name);
  EXPECT_EQ(a.gravity, b.gravity);
  for (auto [x, y] : {std::pair{a.torso, b.torso}, {a.femur, b.femur}, {a.tibia, b.tibia}}) {
    EXPECT_EQ(x.length, y.length);
    EXPECT_EQ(x.mass, y.mass);
    EXPECT_EQ(x.com, y.com);
    EXPECT_EQ(x.inertia, y.inertia);
  }
  EXPECT_EQ(a.rotor_inertia, b.rotor_inertia);
  EXPECT_EQ(a.coulomb.hip, b.coulomb.hip);
  EXPECT_EQ(a.coulomb.knee, b.coulomb.knee);
  EXPECT_EQ(a.viscous.hip, b.viscous.hip);
  EXPECT_EQ(a.viscous.knee, b.viscous.knee);
}

// ---- robot -------------------------------------------------------------------------------------------

TEST(RobotDocument, RoundTrips) {
  for (const Robot& r : {rabbit(), distinct_robot()}) {
    const json doc = json::parse(robot_to_json(r).dump());  // through text
    EXPECT_EQ(doc["schema"], kRobotSchema);
    expect_same(robot_from_json(doc, Robot{}), r);
  }
  // fields present override the base, the rest is kept
  const Robot partial = robot_from_json(json{{"links", {{"femur", {{"mass", 7.5}}}}}}, rabbit());
  EXPECT_EQ(partial.femur.mass, 7.5);
  EXPECT_EQ(partial.tibia.mass, rabbit().tibia.mass);
  EXPECT_EQ(partial.name, "rabbit");
}

TEST(RobotDocument, EveryBadInputNamesItsField) {
  const json good = robot_to_json(rabbit());
  auto with = [&](const json::json_pointer& ptr, const json& value) {
    json d = good;
    d[ptr] = value;
    return d;
  };
  auto parse = [](const json& d) { return [d] { robot_from_json(d, rabbit()); }; };
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  expect_error(parse(with(json::json_pointer("/colour"), "red")), "robot.colour", "unknown");
  expect_error(parse(with(json::json_pointer("/links/torso/colour"), 1)), "robot.links.torso.colour", "unknown");
  expect_error(parse(with(json::json_pointer("/links/ankle"), json::object())), "robot.links.ankle", "unknown");
  expect_error(parse(with(json::json_pointer("/gravity"), "9.81")), "robot.gravity", "number");
  expect_error(parse(with(json::json_pointer("/links"), 3)), "robot.links", "object");
  expect_error(parse(with(json::json_pointer("/links/femur"), json::array())), "robot.links.femur", "object");
  expect_error(parse(with(json::json_pointer("/links/femur/mass"), -1.0)), "robot.links.femur.mass", "[");
  expect_error(parse(with(json::json_pointer("/links/torso/length"), 0.0)), "robot.links.torso.length");
  expect_error(parse(with(json::json_pointer("/rotor_inertia"), 1e9)), "robot.rotor_inertia");
  expect_error(parse(with(json::json_pointer("/friction/coulomb/knee"), nan)), "robot.friction.coulomb.knee", "finite");
  expect_error(parse(with(json::json_pointer("/friction/viscous/hip"), inf)), "robot.friction.viscous.hip", "finite");
  expect_error(parse(with(json::json_pointer("/friction/viscous/hip"), true)), "robot.friction.viscous.hip");
  expect_error(parse(with(json::json_pointer("/links/tibia/com"), 0.5)), "robot.links.tibia.com", "link length");
  expect_error(parse(with(json::json_pointer("/links/torso/com"), 0.7)), "robot.links.torso.com");
  expect_error(parse(with(json::json_pointer("/schema"), "gaitsynth.robot/2")), "robot.schema");
  expect_error(parse(with(json::json_pointer("/name"), 42)), "robot.name");
  expect_error(parse(with(json::json_pointer("/name"), "")), "robot.name");
  expect_error(parse(json::array()), "robot", "object");
  // the prefix names where the document sits
  expect_error([&] { robot_from_json(with(json::json_pointer("/gravity"), -1), rabbit(), "request.robot"); },
               "request.robot.gravity");
}

// ---- limits ------------------------------------------------------------------------------------------

TEST(LimitsDocument, RoundTrips) {
  Limits l = default_limits();
  l.torque_template = {{0, 150}, {5, 150}, {10, 80}};
  l.max_joint_rate = 10;
  l.friction_coefficient = 0.6;
  l.min_normal_force = 15;
  l.swing_clearance = 0.04;
  l.joint_stops = {-4.0, -2.0, -4.1, -2.1};
  l.leg_reach_margin = 0.01;
  l.min_alpha_rate = 0.03;
  for (const Limits& x : {default_limits(), l}) {
    const json doc = json::parse(limits_to_json(x).dump());
    EXPECT_EQ(doc["schema"], kLimitsSchema);
    const Limits y = limits_from_json(doc, Limits{});
    EXPECT_EQ(y.torque_template, x.torque_template);
    EXPECT_EQ(y.max_joint_rate, x.max_joint_rate);
    EXPECT_EQ(y.friction_coefficient, x.friction_coefficient);
    EXPECT_EQ(y.min_normal_force, x.min_normal_force);
    EXPECT_EQ(y.swing_clearance, x.swing_clearance);
    EXPECT_EQ(y.joint_stops.hip_min, x.joint_stops.hip_min);
    EXPECT_EQ(y.joint_stops.hip_max, x.joint_stops.hip_max);
    EXPECT_EQ(y.joint_stops.knee_min, x.joint_stops.knee_min);
    EXPECT_EQ(y.joint_stops.knee_max, x.joint_stops.knee_max);
    EXPECT_EQ(y.leg_reach_margin, x.leg_reach_margin);
    EXPECT_EQ(y.min_alpha_rate, x.min_alpha_rate);
  }
}

TEST(LimitsDocument, EveryBadInputNamesItsField) {
  const json good = limits_to_json(default_limits());
  auto with = [&](const char* ptr, const json& value) {
    json d = good;
    d[json::json_pointer(ptr)] = value;
    return d;
  };
  auto parse = [](const json& d) { return [d] { limits_from_json(d, default_limits()); }; };
  expect_error(parse(with("/speed_limit", 1)), "limits.speed_limit", "unknown");
  expect_error(parse(with("/joint_stops/ankle", json::object())), "limits.joint_stops.ankle", "unknown");
  expect_error(parse(with("/joint_stops/hip/mid", -3)), "limits.joint_stops.hip.mid", "unknown");
  expect_error(parse(with("/friction_coefficient", "high")), "limits.friction_coefficient", "number");
  expect_error(parse(with("/friction_coefficient", 0.0)), "limits.friction_coefficient");
  expect_error(parse(with("/max_joint_rate", std::numeric_limits<double>::infinity())), "limits.max_joint_rate", "finite");
  expect_error(parse(with("/swing_clearance", 2.0)), "limits.swing_clearance");
  expect_error(parse(with("/joint_stops/knee/min", 1.0)), "limits.joint_stops.knee.min");
  expect_error(parse(with("/joint_stops/hip/min", -1.0)), "limits.joint_stops.hip", "below");
  // the motor template
  expect_error(parse(with("/torque_template", "flat")), "limits.torque_template");
  expect_error(parse(with("/torque_template", json::array())), "limits.torque_template");
  expect_error(parse(with("/torque_template", json::parse("[[1, 140], [12, 140]]"))), "limits.torque_template[0][0]",
               "rate 0");
  expect_error(parse(with("/torque_template", json::parse("[[0, 140], [12, 140], [12, 100]]"))),
               "limits.torque_template[2][0]", "increase");
  expect_error(parse(with("/torque_template", json::parse("[[0, 140], [12]]"))), "limits.torque_template[1]");
  expect_error(parse(with("/torque_template", json::parse("[[0, 140], [12, -5]]"))), "limits.torque_template[1][1]");
  expect_error(parse(with("/torque_template", json::parse("[[0, 140], [12, \"x\"]]"))), "limits.torque_template[1][1]");
  expect_error(parse(with("/schema", kRobotSchema)), "limits.schema");
}

// ---- parameters --------------------------------------------------------------------------------------

Parameters some_parameters() {
  const GaitEvaluator ev(rabbit(), default_limits(), EvaluationSettings{});
  return initial_guess(ev, 0.3);
}

TEST(ParametersDocument, RoundTripsExactly) {
  const Parameters p = some_parameters();
  const json doc = json::parse(parameters_to_json(p).dump());
  EXPECT_EQ(doc["schema"], kParametersSchema);
  EXPECT_EQ(doc.size(), kParameterCount + 1u);
  for (int i = 0; i < kParameterCount; ++i) EXPECT_EQ(doc[kParameterNames[i]].get<double>(), p[i]);
  EXPECT_EQ(parameters_from_json(doc), p);  // bit for bit through text
}

TEST(ParametersDocument, EveryBadInputNamesItsField) {
  const json good = parameters_to_json(some_parameters());
  auto parse = [](const json& d) { return [d] { parameters_from_json(d); }; };
  json d = good;
  d["alpha_fss"] = 1.0;  // the paper's misprint is not a parameter name
  expect_error(parse(d), "parameters.alpha_fss", "unknown");
  d = good;
  d.erase("theta_int");
  expect_error(parse(d), "parameters.theta_int", "missing");
  d = good;
  d["T_ds"] = "0.1";
  expect_error(parse(d), "parameters.T_ds", "number");
  d = good;
  d["d"] = 1e4;
  expect_error(parse(d), "parameters.d");
  d = good;
  d["y_p_int"] = std::numeric_limits<double>::quiet_NaN();
  expect_error(parse(d), "parameters.y_p_int", "finite");
  d = good;
  d["schema"] = kResultSchema;
  expect_error(parse(d), "parameters.schema");
  expect_error(parse(json(3.0)), "parameters");
}

// ---- solver ------------------------------------------------------------------------------------------

TEST(SolverDocument, StatusAndAlgorithmNamesRoundTrip) {
  for (OptimizeStatus s : {OptimizeStatus::kOptimal, OptimizeStatus::kFeasibleNotConverged, OptimizeStatus::kInfeasible,
                           OptimizeStatus::kUndefined, OptimizeStatus::kCancelled, OptimizeStatus::kTimeLimit})
    EXPECT_EQ(parse_status(status_name(s)), s) << status_name(s);
  EXPECT_STREQ(status_name(OptimizeStatus::kFeasibleNotConverged), "feasible_not_converged");
  EXPECT_EQ(parse_status("finished"), std::nullopt);
  EXPECT_EQ(parse_algorithm(algorithm_name(Algorithm::kAuglag)), Algorithm::kAuglag);
  EXPECT_STREQ(algorithm_name(Algorithm::kSlsqp), "slsqp");
  EXPECT_EQ(parse_algorithm("bfgs"), std::nullopt);
}

TEST(SolverDocument, RoundTrips) {
  SolverOptions s;
  s.algorithm = Algorithm::kAuglag;
  s.max_iterations = 123;
  s.time_limit_s = 12.5;
  s.multistart = 3;
  s.seed = 42;
  s.friction_smoothing = {0.5, 0.1, 0.02};
  s.ss_intervals = 40;
  s.ds_intervals = 10;
  for (const SolverOptions& x : {SolverOptions{}, s}) {
    const SolverOptions y = solver_from_json(json::parse(solver_to_json(x).dump()), SolverOptions{});
    EXPECT_EQ(y.algorithm, x.algorithm);
    EXPECT_EQ(y.max_iterations, x.max_iterations);
    EXPECT_EQ(y.time_limit_s, x.time_limit_s);
    EXPECT_EQ(y.multistart, x.multistart);
    EXPECT_EQ(y.seed, x.seed);
    EXPECT_EQ(y.friction_smoothing, x.friction_smoothing);
    EXPECT_EQ(y.ss_intervals, x.ss_intervals);
    EXPECT_EQ(y.ds_intervals, x.ds_intervals);
  }
}

TEST(SolverDocument, EveryBadInputNamesItsField) {
  auto parse = [](const json& d) { return [d] { solver_from_json(d, SolverOptions{}); }; };
  expect_error(parse(json{{"algorithm", "bfgs"}}), "solver.algorithm");
  expect_error(parse(json{{"algorithm", 1}}), "solver.algorithm");
  expect_error(parse(json{{"max_iterations", 1.5}}), "solver.max_iterations", "integer");
  expect_error(parse(json{{"max_iterations", 0}}), "solver.max_iterations");
  expect_error(parse(json{{"time_limit_s", "long"}}), "solver.time_limit_s", "number");
  expect_error(parse(json{{"multistart", 1000}}), "solver.multistart");
  expect_error(parse(json{{"seed", -1}}), "solver.seed");
  expect_error(parse(json{{"ss_intervals", 25}}), "solver.ss_intervals", "even");
  expect_error(parse(json{{"ds_intervals", 2}}), "solver.ds_intervals");
  expect_error(parse(json{{"friction_smoothing", 0.1}}), "solver.friction_smoothing", "array");
  expect_error(parse(json{{"friction_smoothing", {0.2, -0.1}}}), "solver.friction_smoothing[1]");
  expect_error(parse(json{{"friction_smoothing", {0.2, std::numeric_limits<double>::infinity()}}}),
               "solver.friction_smoothing[1]", "finite");
  expect_error(parse(json{{"tolerance", 1e-6}}), "solver.tolerance", "unknown");
  expect_error(parse(json::array()), "solver");
}

// ---- result ------------------------------------------------------------------------------------------

TEST(ResultDocument, CarriesTransitions) {
  OptimizeRequest request;
  request.robot = rabbit();
  request.limits = default_limits();
  OptimizeResult result;
  const GaitEvaluator ev(request.robot, request.limits, verification_settings(request));
  result.parameters = initial_guess(ev, request.speed);
  json doc = json::parse(result_to_json(request, result).dump());
  EXPECT_EQ(doc["transitions"], "paper");
  EXPECT_EQ(result_from_json(doc).request.transitions, Transitions::kPaper);
  request.transitions = Transitions::kSmooth;
  doc = json::parse(result_to_json(request, result).dump());
  EXPECT_EQ(doc["transitions"], "smooth");
  EXPECT_EQ(result_from_json(doc).request.transitions, Transitions::kSmooth);
  // a stored result of before the option is the paper's gait
  doc.erase("transitions");
  EXPECT_EQ(result_from_json(doc).request.transitions, Transitions::kPaper);
  doc["transitions"] = "soft";
  try {
    result_from_json(doc);
    ADD_FAILURE();
  } catch (const DocumentError& e) {
    EXPECT_EQ(e.path(), "result.transitions");
  }
}

TEST(ResultDocument, RoundTrips) {
  OptimizeRequest request;
  request.speed = 0.35;
  request.robot = distinct_robot();
  request.limits = default_limits();
  request.limits.min_normal_force = 25;
  request.coulomb_friction = false;
  request.solver.seed = 9;
  request.solver.friction_smoothing = {0.3};
  OptimizeResult result;
  const GaitEvaluator ev(request.robot, request.limits, verification_settings(request));
  result.parameters = initial_guess(ev, request.speed);
  Evaluation e = ev.make_evaluation();
  ev.evaluate(result.parameters, e);
  result.defined = e.defined;
  result.feasible = false;
  result.criterion = e.criterion;
  result.ss_duration = e.ss_duration;
  result.ds_duration = e.ds_duration;
  result.status = OptimizeStatus::kInfeasible;
  result.algorithm = Algorithm::kSlsqp;
  result.iterations = 17;
  result.evaluations = 321;
  result.elapsed_s = 0.25;
  result.limiting_constraint = "normal_force.double_support";

  const json doc = json::parse(result_to_json(request, result).dump());
  EXPECT_EQ(doc["schema"], kResultSchema);
  // the documents' fields
  for (const char* f : {"speed", "step_length", "single_support_duration", "double_support_duration", "criterion",
                        "feasible", "parameters", "constraints", "solver", "robot", "limits"})
    EXPECT_TRUE(doc.contains(f)) << f;
  EXPECT_EQ(doc["parameters"].size(), static_cast<size_t>(kParameterCount));
  for (const char* f : {"algorithm", "iterations", "evaluations", "elapsed_s", "status"})
    EXPECT_TRUE(doc["solver"].contains(f)) << f;
  ASSERT_EQ(doc["constraints"].size(), ev.layout().groups.size());
  for (const json& c : doc["constraints"])
    for (const char* f : {"name", "level", "value", "satisfied"}) EXPECT_TRUE(c.contains(f)) << f;

  const StoredGait back = result_from_json(doc);
  EXPECT_EQ(back.request.speed, request.speed);
  EXPECT_EQ(back.request.coulomb_friction, false);
  expect_same(back.request.robot, request.robot);
  EXPECT_EQ(back.request.limits.min_normal_force, 25);
  EXPECT_EQ(back.request.solver.seed, 9u);
  EXPECT_EQ(back.request.solver.friction_smoothing, request.solver.friction_smoothing);
  EXPECT_EQ(back.result.parameters, result.parameters);
  EXPECT_EQ(back.result.feasible, result.feasible);
  EXPECT_EQ(back.result.defined, result.defined);
  EXPECT_EQ(back.result.criterion, result.criterion);
  EXPECT_EQ(back.result.ss_duration, result.ss_duration);
  EXPECT_EQ(back.result.ds_duration, result.ds_duration);
  EXPECT_EQ(back.result.status, result.status);
  EXPECT_EQ(back.result.algorithm, result.algorithm);
  // and it re-creates the same gait
  const Trajectory a = trajectory_of(back, 1, 0.02);
  const Trajectory b = sample_trajectory(ev, result.parameters, 1, 0.02);
  ASSERT_EQ(a.samples.size(), b.samples.size());
  EXPECT_EQ(a.criterion, b.criterion);
  EXPECT_EQ(a.samples.back().hip, b.samples.back().hip);

  // a bad nested document names its place
  json bad = doc;
  bad["robot"]["gravity"] = 0;
  expect_error([&] { result_from_json(bad); }, "result.robot.gravity");
  bad = doc;
  bad["parameters"].erase("d");
  expect_error([&] { result_from_json(bad); }, "result.parameters.d");
}

// ---- trajectory --------------------------------------------------------------------------------------

class TrajectoryDocument : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    evaluator_ = new GaitEvaluator(rabbit(), default_limits(), EvaluationSettings{});
    trajectory_ = new Trajectory(sample_trajectory(*evaluator_, initial_guess(*evaluator_, 0.3), 3, 0.01));
  }
  static void TearDownTestSuite() {
    delete trajectory_;
    delete evaluator_;
  }
  static GaitEvaluator* evaluator_;
  static Trajectory* trajectory_;
};
GaitEvaluator* TrajectoryDocument::evaluator_ = nullptr;
Trajectory* TrajectoryDocument::trajectory_ = nullptr;

void expect_point(const json& v, const std::string& what) {
  ASSERT_TRUE(v.is_array()) << what;
  ASSERT_EQ(v.size(), 2u) << what;
  EXPECT_TRUE(v[0].is_number() && v[1].is_number()) << what;
}

void expect_keys(const json& v, const std::set<std::string>& keys, const std::string& what) {
  ASSERT_TRUE(v.is_object()) << what;
  std::set<std::string> got;
  for (auto it = v.begin(); it != v.end(); ++it) {
    got.insert(it.key());
    EXPECT_TRUE(it.value().is_number()) << what << "." << it.key();
  }
  EXPECT_EQ(got, keys) << what;
}

TEST_F(TrajectoryDocument, HasEveryFieldOfTheSpecWithItsShape) {
  const Trajectory& t = *trajectory_;
  const json doc = json::parse(trajectory_to_json(t, rabbit()).dump());
  EXPECT_EQ(doc["schema"], kTrajectorySchema);
  EXPECT_EQ(doc["robot"]["schema"], kRobotSchema);
  for (const char* f : {"speed", "step_length", "single_support_duration", "double_support_duration", "criterion"})
    EXPECT_TRUE(doc[f].is_number()) << f;
  EXPECT_EQ(doc["half_steps"], 3);
  ASSERT_TRUE(doc["samples"].is_array());
  ASSERT_EQ(doc["samples"].size(), t.samples.size());
  const std::set<std::string> links = {"torso", "a_femur", "b_femur", "a_tibia", "b_tibia"};
  const std::set<std::string> joints = {"a_hip", "a_knee", "b_hip", "b_knee"};
  const std::set<std::string> fields = {"t",      "support", "hip",      "hip_velocity", "hip_acceleration",
                                        "angles", "angular_velocities",  "angular_accelerations",
                                        "knees",  "feet",    "torso_top", "com",         "joint_angles",
                                        "joint_rates", "motor_torques",  "joint_torques", "reactions", "q"};
  std::string previous_support;
  std::vector<std::string> phases;
  for (size_t i = 0; i < doc["samples"].size(); ++i) {
    const json& s = doc["samples"][i];
    const std::string at = "samples[" + std::to_string(i) + "]";
    std::set<std::string> got;
    for (auto it = s.begin(); it != s.end(); ++it) got.insert(it.key());
    ASSERT_EQ(got, fields) << at;
    EXPECT_TRUE(s["t"].is_number());
    const std::string support = s["support"];
    EXPECT_TRUE(support == "a" || support == "b" || support == "double") << at;
    if (support != previous_support) phases.push_back(support), previous_support = support;
    for (const char* f : {"hip", "hip_velocity", "hip_acceleration", "torso_top", "com"}) expect_point(s[f], at + "." + f);
    for (const char* f : {"angles", "angular_velocities", "angular_accelerations"}) expect_keys(s[f], links, at + "." + f);
    for (const char* f : {"joint_angles", "joint_rates", "motor_torques", "joint_torques"})
      expect_keys(s[f], joints, at + "." + f);
    for (const char* f : {"knees", "feet", "reactions"}) {
      ASSERT_TRUE(s[f].is_object() && s[f].size() == 2) << at << "." << f;
      expect_point(s[f]["a"], at + "." + f + ".a");
      expect_point(s[f]["b"], at + "." + f + ".b");
    }
    ASSERT_TRUE(s["q"].is_array() && s["q"].size() == 5) << at;
    // a foot in the air carries no reaction
    if (support == "a") {
      EXPECT_EQ(s["reactions"]["b"], json::array({0.0, 0.0})) << at;
    }
    if (support == "b") {
      EXPECT_EQ(s["reactions"]["a"], json::array({0.0, 0.0})) << at;
    }
    // values are the struct's
    EXPECT_EQ(s["t"].get<double>(), t.samples[i].t);
    EXPECT_EQ(s["hip"][1].get<double>(), t.samples[i].hip.y());
    EXPECT_EQ(s["angles"]["b_tibia"].get<double>(), t.samples[i].angles[kTibiaB]);
    EXPECT_EQ(s["joint_torques"]["a_knee"].get<double>(), t.samples[i].joint_torques[kKneeA]);
    EXPECT_EQ(s["q"][4].get<double>(), t.samples[i].q[4]);
  }
  // half step k: SS on a for even k, on b for odd k, then DS
  EXPECT_EQ(phases, (std::vector<std::string>{"a", "double", "b", "double", "a", "double"}));
  // the first SS stands on leg a with its foot at x = 0
  EXPECT_EQ(doc["samples"][0]["feet"]["a"], json::array({0.0, 0.0}));
}

TEST_F(TrajectoryDocument, CsvHasAHeaderAndOneLinePerSample) {
  const Trajectory& t = *trajectory_;
  const std::string csv = trajectory_to_csv(t);
  std::istringstream in(csv);
  std::string line;
  std::vector<std::string> lines;
  while (std::getline(in, line)) lines.push_back(line);
  ASSERT_EQ(lines.size(), t.samples.size() + 2);
  // the comment line: schema version and units, no comma to shift a naive reader's columns
  EXPECT_THAT(lines[0], ::testing::StartsWith("# gaitsynth.trajectory/1 csv;"));
  for (const char* unit : {"t s", "positions m", "torques N m", "reactions N", "rad/s"})
    EXPECT_THAT(lines[0], HasSubstr(unit));
  EXPECT_EQ(lines[0].find(','), std::string::npos);
  lines.erase(lines.begin());
  auto columns = [](const std::string& l) { return std::count(l.begin(), l.end(), ',') + 1; };
  const auto header = columns(lines[0]);
  // t, support, 3 vectors, 3×5 link values, 6 points, 4×4 joint values, 2 reactions, 5 q
  EXPECT_EQ(header, 2 + 6 + 15 + 12 + 16 + 4 + 5);
  EXPECT_THAT(lines[0], ::testing::StartsWith("t,support,"));
  for (const char* name : {"hip_x", "angle_torso", "foot_b_y", "motor_torque_a_knee", "reaction_b_y", "q_delta4"})
    EXPECT_THAT(lines[0], HasSubstr(name));
  for (size_t i = 1; i < lines.size(); ++i) {
    EXPECT_EQ(columns(lines[i]), header) << "line " << i;
    std::istringstream cells(lines[i]);
    std::string first;
    std::getline(cells, first, ',');
    EXPECT_NEAR(std::stod(first), t.samples[i - 1].t, 1e-9 * (1 + t.samples[i - 1].t));
  }
}

// ---- the trajectory written a piece at a time ---------------------------------------------------

std::string written_in_pieces(const Trajectory& t, TrajectoryFormat format, std::size_t min_bytes, int* pieces) {
  TrajectoryTextWriter writer(std::make_shared<const Trajectory>(t), rabbit(), format);
  std::string all, piece;
  *pieces = 0;
  while (writer.next(piece, min_bytes)) {
    EXPECT_FALSE(piece.empty());
    all += piece;
    piece.clear();
    ++*pieces;
  }
  EXPECT_TRUE(writer.finished());
  EXPECT_FALSE(writer.next(piece, min_bytes));  // stays finished
  EXPECT_TRUE(piece.empty());
  return all;
}

TEST_F(TrajectoryDocument, JsonWrittenInPiecesIsTheDocumentByteForByte) {
  const Trajectory& t = *trajectory_;
  const std::string whole = trajectory_to_json(t, rabbit()).dump(-1, ' ', false, json::error_handler_t::replace);
  int pieces = 0;
  // one sample a piece: the head, every sample, the tail
  EXPECT_EQ(written_in_pieces(t, TrajectoryFormat::kJson, 1, &pieces), whole);
  EXPECT_EQ(pieces, static_cast<int>(t.samples.size()) + 2);
  EXPECT_EQ(written_in_pieces(t, TrajectoryFormat::kJson, 10000, &pieces), whole);
  EXPECT_GT(pieces, 2);
  EXPECT_LT(pieces, static_cast<int>(t.samples.size()));
  EXPECT_EQ(written_in_pieces(t, TrajectoryFormat::kJson, 1u << 30, &pieces), whole);
  EXPECT_EQ(pieces, 1);
  // and with no sample at all
  Trajectory empty = t;
  empty.samples.clear();
  EXPECT_EQ(written_in_pieces(empty, TrajectoryFormat::kJson, 1, &pieces),
            trajectory_to_json(empty, rabbit()).dump(-1, ' ', false, json::error_handler_t::replace));
}

TEST_F(TrajectoryDocument, CsvWrittenInPiecesIsTheTableWithTenDigits) {
  const Trajectory& t = *trajectory_;
  int pieces = 0;
  EXPECT_EQ(written_in_pieces(t, TrajectoryFormat::kCsv, 1, &pieces), trajectory_to_csv(t));
  EXPECT_EQ(pieces, static_cast<int>(t.samples.size()) + 1);  // the header, then one row a piece
  // the rows print as a stream at precision 10 would (the table's historic form)
  std::ostringstream first;
  first.precision(10);
  first << t.samples[1].t << "," << (t.samples[1].support == Support::kDouble ? "double" : t.samples[1].support == Support::kLegA ? "a" : "b")
        << "," << t.samples[1].hip.x() << "," << t.samples[1].hip.y();
  const std::string csv = trajectory_to_csv(t);
  std::istringstream in(csv);
  std::string line;
  for (int i = 0; i < 4; ++i) std::getline(in, line);  // comment, header, row 0, row 1
  EXPECT_EQ(line.substr(0, first.str().size()), first.str());
}

}  // namespace
}  // namespace gaitsynth::io
