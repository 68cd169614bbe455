#include "engine/io/documents.hpp"

#include <cmath>
#include <cstdio>
#include <functional>
#include <numbers>
#include <set>
#include <sstream>

namespace gaitsynth::io {

namespace {

// One numeric field of a document: where it lives, its unit, its range, how to reach it.
template <class T>
struct NumberField {
  const char* path;
  const char* unit;
  double min, max;
  double& (*get)(T&);
  const char* description;
};

#define GS_FIELD(T, path, unit, lo, hi, expr, text) \
  NumberField<T> { path, unit, lo, hi, [](T& x) -> double& { return expr; }, text }

const std::vector<NumberField<Robot>>& robot_fields() {
  static const std::vector<NumberField<Robot>> fields = {
      GS_FIELD(Robot, "gravity", "m/s^2", 0.1, 100, x.gravity, "gravitational acceleration"),
      GS_FIELD(Robot, "links.torso.length", "m", 0.01, 10, x.torso.length, "hip to top of the torso"),
      GS_FIELD(Robot, "links.torso.mass", "kg", 0.01, 10000, x.torso.mass, "torso mass"),
      GS_FIELD(Robot, "links.torso.com", "m", 0, 10, x.torso.com, "torso CoM, from the hip"),
      GS_FIELD(Robot, "links.torso.inertia", "kg m^2", 0, 10000, x.torso.inertia, "torso inertia about its CoM"),
      GS_FIELD(Robot, "links.femur.length", "m", 0.01, 10, x.femur.length, "hip to knee"),
      GS_FIELD(Robot, "links.femur.mass", "kg", 0.01, 10000, x.femur.mass, "femur mass"),
      GS_FIELD(Robot, "links.femur.com", "m", 0, 10, x.femur.com, "femur CoM, from the hip"),
      GS_FIELD(Robot, "links.femur.inertia", "kg m^2", 0, 10000, x.femur.inertia, "femur inertia about its CoM"),
      GS_FIELD(Robot, "links.tibia.length", "m", 0.01, 10, x.tibia.length, "knee to foot"),
      GS_FIELD(Robot, "links.tibia.mass", "kg", 0.01, 10000, x.tibia.mass, "tibia mass"),
      GS_FIELD(Robot, "links.tibia.com", "m", 0, 10, x.tibia.com, "tibia CoM, from the knee"),
      GS_FIELD(Robot, "links.tibia.inertia", "kg m^2", 0, 10000, x.tibia.inertia, "tibia inertia about its CoM"),
      GS_FIELD(Robot, "rotor_inertia", "kg m^2", 0, 1000, x.rotor_inertia, "reflected rotor inertia per joint"),
      GS_FIELD(Robot, "friction.coulomb.hip", "N m", 0, 1000, x.coulomb.hip, "Coulomb friction Γs, hips"),
      GS_FIELD(Robot, "friction.coulomb.knee", "N m", 0, 1000, x.coulomb.knee, "Coulomb friction Γs, knees"),
      GS_FIELD(Robot, "friction.viscous.hip", "N m s/rad", 0, 1000, x.viscous.hip, "viscous friction Fv, hips"),
      GS_FIELD(Robot, "friction.viscous.knee", "N m s/rad", 0, 1000, x.viscous.knee, "viscous friction Fv, knees"),
  };
  return fields;
}

const std::vector<NumberField<Limits>>& limit_fields() {
  static const std::vector<NumberField<Limits>> fields = {
      GS_FIELD(Limits, "max_joint_rate", "rad/s", 0.01, 1000, x.max_joint_rate, "|ω| bound of every joint"),
      GS_FIELD(Limits, "friction_coefficient", "", 0.01, 10, x.friction_coefficient, "μ of the friction cones"),
      GS_FIELD(Limits, "min_normal_force", "N", 0, 100000, x.min_normal_force, "normal force of a supporting foot"),
      GS_FIELD(Limits, "swing_clearance", "m", 0, 1, x.swing_clearance, "y_max of the clearance parabola"),
      GS_FIELD(Limits, "joint_stops.hip.min", "rad", -2 * std::numbers::pi, 0, x.joint_stops.hip_min,
               "δ2 and δ2−δ3 lower stop (paper convention)"),
      GS_FIELD(Limits, "joint_stops.hip.max", "rad", -2 * std::numbers::pi, 0, x.joint_stops.hip_max,
               "δ2 and δ2−δ3 upper stop"),
      GS_FIELD(Limits, "joint_stops.knee.min", "rad", -2 * std::numbers::pi, 0, x.joint_stops.knee_min,
               "δ1 and δ4 lower stop"),
      GS_FIELD(Limits, "joint_stops.knee.max", "rad", -2 * std::numbers::pi, 0, x.joint_stops.knee_max,
               "δ1 and δ4 upper stop"),
      GS_FIELD(Limits, "leg_reach_margin", "", 0, 0.5, x.leg_reach_margin, "hip-foot distance ≤ (1−margin)(l_f+l_t)"),
      GS_FIELD(Limits, "min_alpha_rate", "rad/s", 0, 10, x.min_alpha_rate, "α̇ ≤ −this in both phases"),
  };
  return fields;
}

#undef GS_FIELD

std::string join(const std::string& a, const std::string& b) { return a.empty() ? b : a + "." + b; }


std::string type_name(const json& v) { return v.type_name(); }

void check_schema(const json& doc, const char* schema, const std::string& where) {
  if (!doc.is_object()) throw DocumentError(where, "must be a JSON object, got " + type_name(doc));
  if (doc.contains("schema")) {
    const json& s = doc["schema"];
    if (!s.is_string() || s.get<std::string>() != schema)
      throw DocumentError(join(where, "schema"), std::string("must be \"") + schema + "\", got " + s.dump());
  }
}

// Apply every field of `doc` to `target` through the table; anything not in it is an error.
template <class T>
void apply_fields(const json& doc, const std::vector<NumberField<T>>& table, T& target, const std::string& where,
                  const std::set<std::string>& extra_leaves, const std::string& prefix = "") {
  for (auto it = doc.begin(); it != doc.end(); ++it) {
    const std::string rel = prefix.empty() ? it.key() : prefix + "." + it.key();
    if (extra_leaves.count(rel)) continue;
    const NumberField<T>* field = nullptr;
    bool is_prefix = false;
    for (const auto& f : table) {
      const std::string p = f.path;
      if (p == rel) field = &f;
      else if (p.rfind(rel + ".", 0) == 0) is_prefix = true;
    }
    if (field) {
      field->get(target) = require_number(it.value(), join(where, rel), field->min, field->max, field->unit);
    } else if (is_prefix) {
      if (!it.value().is_object())
        throw DocumentError(join(where, rel), "must be a JSON object, got " + type_name(it.value()));
      apply_fields(it.value(), table, target, where, extra_leaves, rel);
    } else {
      throw DocumentError(join(where, rel), "unknown field");
    }
  }
}

template <class T>
void put_fields(json& doc, const std::vector<NumberField<T>>& table, const T& source) {
  T copy = source;
  for (const auto& f : table) {
    json* node = &doc;
    std::string path = f.path;
    size_t start = 0, dot;
    while ((dot = path.find('.', start)) != std::string::npos) {
      node = &(*node)[path.substr(start, dot - start)];
      start = dot + 1;
    }
    (*node)[path.substr(start)] = f.get(copy);
  }
}

}  // namespace

double require_number(const json& v, const std::string& path, double min, double max, const char* unit) {
  if (!v.is_number()) throw DocumentError(path, "must be a number, got " + type_name(v));
  const double x = v.get<double>();
  const std::string u = (unit && *unit) ? std::string(" ") + unit : "";
  if (!std::isfinite(x)) throw DocumentError(path, "must be a finite number");
  if (x < min || x > max)
    throw DocumentError(path, "must be in [" + number_text(min) + ", " + number_text(max) + "]" + u + ", got " +
                                  number_text(x));
  return x;
}

void reject_unknown_fields(const json& object, std::initializer_list<const char*> allowed, const std::string& where) {
  if (!object.is_object()) throw DocumentError(where, "must be a JSON object, got " + type_name(object));
  for (auto it = object.begin(); it != object.end(); ++it) {
    bool known = false;
    for (const char* a : allowed) known = known || it.key() == a;
    if (!known) throw DocumentError(join(where, it.key()), "unknown field");
  }
}

json robot_to_json(const Robot& robot) {
  json doc;
  doc["schema"] = kRobotSchema;
  doc["name"] = robot.name;
  put_fields(doc, robot_fields(), robot);
  return doc;
}

Robot robot_from_json(const json& doc, const Robot& base, const std::string& where) {
  check_schema(doc, kRobotSchema, where);
  Robot robot = base;
  if (doc.contains("name")) {
    const json& n = doc["name"];
    if (!n.is_string() || n.get<std::string>().empty() || n.get<std::string>().size() > 64)
      throw DocumentError(join(where, "name"), "must be a string of 1 to 64 characters");
    robot.name = n.get<std::string>();
  }
  apply_fields(doc, robot_fields(), robot, where, {"schema", "name"});
  for (const auto& [name, link] : {std::pair{"torso", &robot.torso}, {"femur", &robot.femur}, {"tibia", &robot.tibia}}) {
    if (link->com > link->length)
      throw DocumentError(join(where, std::string("links.") + name + ".com"),
                          "must not exceed the link length " + number_text(link->length) + " m, got " +
                              number_text(link->com));
  }
  return robot;
}

json limits_to_json(const Limits& limits) {
  json doc;
  doc["schema"] = kLimitsSchema;
  doc["torque_template"] = json::array();
  for (const auto& pt : limits.torque_template) doc["torque_template"].push_back({pt[0], pt[1]});
  put_fields(doc, limit_fields(), limits);
  return doc;
}

Limits limits_from_json(const json& doc, const Limits& base, const std::string& where) {
  check_schema(doc, kLimitsSchema, where);
  Limits limits = base;
  if (doc.contains("torque_template")) {
    const std::string path = join(where, "torque_template");
    const json& t = doc["torque_template"];
    if (!t.is_array() || t.empty() || t.size() > 64)
      throw DocumentError(path, "must be an array of 1 to 64 [rate, torque] pairs");
    limits.torque_template.clear();
    for (size_t i = 0; i < t.size(); ++i) {
      const std::string pi = path + "[" + std::to_string(i) + "]";
      if (!t[i].is_array() || t[i].size() != 2) throw DocumentError(pi, "must be a [rate, torque] pair");
      const double w = require_number(t[i][0], pi + "[0]", 0, 1000, "rad/s");
      const double g = require_number(t[i][1], pi + "[1]", 0.001, 100000, "N m");
      if (i == 0 && w != 0) throw DocumentError(pi + "[0]", "the template must start at rate 0");
      if (i > 0 && w <= limits.torque_template.back()[0])
        throw DocumentError(pi + "[0]", "rates must increase strictly");
      limits.torque_template.push_back({w, g});
    }
  }
  apply_fields(doc, limit_fields(), limits, where, {"schema", "torque_template"});
  if (limits.joint_stops.hip_min >= limits.joint_stops.hip_max)
    throw DocumentError(join(where, "joint_stops.hip"), "min must be below max");
  if (limits.joint_stops.knee_min >= limits.joint_stops.knee_max)
    throw DocumentError(join(where, "joint_stops.knee"), "min must be below max");
  return limits;
}

json parameters_to_json(const Parameters& p) {
  json doc;
  doc["schema"] = kParametersSchema;
  for (int i = 0; i < kParameterCount; ++i) doc[kParameterNames[i]] = p[i];
  return doc;
}

Parameters parameters_from_json(const json& doc, const std::string& where) {
  check_schema(doc, kParametersSchema, where);
  Parameters p;
  for (auto it = doc.begin(); it != doc.end(); ++it) {
    if (it.key() == "schema") continue;
    bool known = false;
    for (const char* n : kParameterNames) known = known || it.key() == n;
    if (!known) throw DocumentError(join(where, it.key()), "unknown parameter");
  }
  for (int i = 0; i < kParameterCount; ++i) {
    const std::string path = join(where, kParameterNames[i]);
    if (!doc.contains(kParameterNames[i])) throw DocumentError(path, "missing (all 18 parameters are required)");
    p[i] = require_number(doc[kParameterNames[i]], path, -1000, 1000);
  }
  return p;
}

json constraints_to_json(const GaitEvaluator& ev, const Evaluation& e) {
  json out = json::array();
  for (const ConstraintGroup& g : ev.layout().groups) {
    const double v = ev.group_value(g, e.g);
    out.push_back({{"name", g.name},
                   {"level", g.level},
                   {"kind", g.kind == ConstraintKind::kEquality ? "equality" : "inequality"},
                   {"value", v},
                   {"satisfied", v <= kConstraintTolerance}});
  }
  return out;
}

json evaluation_to_json(const GaitEvaluator& ev, const Parameters& p, const Evaluation& e) {
  json doc;
  doc["schema"] = kEvaluationSchema;
  doc["speed"] = ev.settings().speed;
  doc["step_length"] = p[kStepLength];
  doc["single_support_duration"] = e.ss_duration;
  doc["double_support_duration"] = e.ds_duration;
  doc["criterion"] = e.criterion;
  doc["defined"] = e.defined;
  doc["feasible"] = ev.feasible(e);
  doc["parameters"] = parameters_to_json(p);
  doc["constraints"] = constraints_to_json(ev, e);
  return doc;
}

namespace {

const char* const kLinkKeys[5] = {"torso", "a_femur", "b_femur", "a_tibia", "b_tibia"};
const char* const kJointKeys[4] = {"a_hip", "a_knee", "b_hip", "b_knee"};

json vec(const Eigen::Vector2d& v) { return json::array({v.x(), v.y()}); }

const char* support_name(Support s) {
  switch (s) {
    case Support::kLegA: return "a";
    case Support::kLegB: return "b";
    default: return "double";
  }
}

}  // namespace

json trajectory_header_to_json(const Trajectory& traj, const Robot& robot) {
  json doc;
  doc["schema"] = kTrajectorySchema;
  doc["robot"] = robot_to_json(robot);
  doc["speed"] = traj.speed;
  doc["step_length"] = traj.step_length;
  doc["single_support_duration"] = traj.ss_duration;
  doc["double_support_duration"] = traj.ds_duration;
  doc["criterion"] = traj.criterion;
  doc["half_steps"] = traj.half_steps;
  doc["limits"] = limits_to_json(traj.limits);
  doc["samples"] = json::array();
  return doc;
}

json trajectory_sample_to_json(const TrajectorySample& s) {
  json j;
  j["t"] = s.t;
  j["support"] = support_name(s.support);
  j["hip"] = vec(s.hip);
  j["hip_velocity"] = vec(s.hip_velocity);
  j["hip_acceleration"] = vec(s.hip_acceleration);
  for (int i = 0; i < 5; ++i) {
    j["angles"][kLinkKeys[i]] = s.angles[i];
    j["angular_velocities"][kLinkKeys[i]] = s.angular_velocities[i];
    j["angular_accelerations"][kLinkKeys[i]] = s.angular_accelerations[i];
  }
  j["knees"] = {{"a", vec(s.knee_a)}, {"b", vec(s.knee_b)}};
  j["feet"] = {{"a", vec(s.foot_a)}, {"b", vec(s.foot_b)}};
  j["torso_top"] = vec(s.torso_top);
  j["com"] = vec(s.com);
  for (int i = 0; i < 4; ++i) {
    j["joint_angles"][kJointKeys[i]] = s.joint_angles[i];
    j["joint_rates"][kJointKeys[i]] = s.joint_rates[i];
    j["motor_torques"][kJointKeys[i]] = s.motor_torques[i];
    j["joint_torques"][kJointKeys[i]] = s.joint_torques[i];
  }
  j["reactions"] = {{"a", vec(s.reaction_a)}, {"b", vec(s.reaction_b)}};
  j["q"] = json::array();
  for (int i = 0; i < 5; ++i) j["q"].push_back(s.q[i]);
  return j;
}

json trajectory_to_json(const Trajectory& traj, const Robot& robot) {
  json doc = trajectory_header_to_json(traj, robot);
  json& samples = doc["samples"];
  for (const TrajectorySample& s : traj.samples) samples.push_back(trajectory_sample_to_json(s));
  return doc;
}

std::string trajectory_csv_header() {
  std::string out = std::string(kTrajectoryCsvComment) + "\n";
  out += "t,support,hip_x,hip_y,hip_vx,hip_vy,hip_ax,hip_ay";
  for (const char* k : kLinkKeys) out += std::string(",angle_") + k;
  for (const char* k : kLinkKeys) out += std::string(",angular_velocity_") + k;
  for (const char* k : kLinkKeys) out += std::string(",angular_acceleration_") + k;
  out += ",knee_a_x,knee_a_y,knee_b_x,knee_b_y,foot_a_x,foot_a_y,foot_b_x,foot_b_y,torso_top_x,torso_top_y,com_x,com_y";
  for (const char* prefix : {"joint_angle_", "joint_rate_", "motor_torque_", "joint_torque_"})
    for (const char* k : kJointKeys) out += std::string(",") + prefix + k;
  out += ",reaction_a_x,reaction_a_y,reaction_b_x,reaction_b_y,q_alpha,q_delta1,q_delta2,q_delta3,q_delta4\n";
  return out;
}

void append_trajectory_csv_row(std::string& out, const TrajectorySample& s) {
  // ten significant digits, as the column table of docs/api.md promises
  const auto field = [&out](double x) {
    char text[32];
    out += ',';
    out.append(text, static_cast<std::size_t>(std::snprintf(text, sizeof text, "%.10g", x)));
  };
  char t[32];
  out.append(t, static_cast<std::size_t>(std::snprintf(t, sizeof t, "%.10g", s.t)));
  out += ',';
  out += support_name(s.support);
  for (const Eigen::Vector2d* v : {&s.hip, &s.hip_velocity, &s.hip_acceleration}) field(v->x()), field(v->y());
  for (const auto* a : {&s.angles, &s.angular_velocities, &s.angular_accelerations})
    for (double x : *a) field(x);
  for (const Eigen::Vector2d* v : {&s.knee_a, &s.knee_b, &s.foot_a, &s.foot_b, &s.torso_top, &s.com})
    field(v->x()), field(v->y());
  for (const auto* a : {&s.joint_angles, &s.joint_rates, &s.motor_torques, &s.joint_torques})
    for (double x : *a) field(x);
  for (const Eigen::Vector2d* v : {&s.reaction_a, &s.reaction_b}) field(v->x()), field(v->y());
  for (int i = 0; i < 5; ++i) field(s.q[i]);
  out += '\n';
}

std::string trajectory_to_csv(const Trajectory& traj) {
  std::string out = trajectory_csv_header();
  for (const TrajectorySample& s : traj.samples) append_trajectory_csv_row(out, s);
  return out;
}

namespace {
constexpr std::pair<OptimizeStatus, const char*> kStatusNames[] = {
    {OptimizeStatus::kOptimal, "optimal"},         {OptimizeStatus::kFeasibleNotConverged, "feasible_not_converged"},
    {OptimizeStatus::kInfeasible, "infeasible"},   {OptimizeStatus::kUndefined, "undefined"},
    {OptimizeStatus::kCancelled, "cancelled"},     {OptimizeStatus::kTimeLimit, "time_limit"}};
constexpr std::pair<Algorithm, const char*> kAlgorithmNames[] = {{Algorithm::kSlsqp, "slsqp"},
                                                                 {Algorithm::kAuglag, "auglag"}};
}  // namespace

const char* status_name(OptimizeStatus status) {
  for (const auto& [s, name] : kStatusNames)
    if (s == status) return name;
  return "undefined";
}

std::optional<OptimizeStatus> parse_status(const std::string& name) {
  for (const auto& [s, n] : kStatusNames)
    if (name == n) return s;
  return std::nullopt;
}

const char* algorithm_name(Algorithm algorithm) {
  for (const auto& [a, name] : kAlgorithmNames)
    if (a == algorithm) return name;
  return "slsqp";
}

std::optional<Algorithm> parse_algorithm(const std::string& name) {
  for (const auto& [a, n] : kAlgorithmNames)
    if (name == n) return a;
  return std::nullopt;
}

json solver_to_json(const SolverOptions& s) {
  return {{"algorithm", algorithm_name(s.algorithm)},
          {"max_iterations", s.max_iterations},
          {"time_limit_s", s.time_limit_s},
          {"multistart", s.multistart},
          {"seed", s.seed},
          {"friction_smoothing", s.friction_smoothing},
          {"ss_intervals", s.ss_intervals},
          {"ds_intervals", s.ds_intervals},
          {"verify_ss_intervals", s.verify_ss_intervals},
          {"verify_ds_intervals", s.verify_ds_intervals}};
}

SolverOptions solver_from_json(const json& doc, const SolverOptions& base, const std::string& where) {
  reject_unknown_fields(doc, {"algorithm", "max_iterations", "time_limit_s", "multistart", "seed",
                              "friction_smoothing", "ss_intervals", "ds_intervals", "verify_ss_intervals",
                              "verify_ds_intervals"},
                        where);
  SolverOptions s = base;
  if (doc.contains("algorithm")) {
    const json& a = doc["algorithm"];
    const std::optional<Algorithm> algorithm = a.is_string() ? parse_algorithm(a.get<std::string>()) : std::nullopt;
    if (!algorithm) throw DocumentError(join(where, "algorithm"), "must be \"slsqp\" or \"auglag\"");
    s.algorithm = *algorithm;
  }
  auto integer = [&](const char* key, double lo, double hi) {
    const double v = require_number(doc[key], join(where, key), lo, hi);
    if (v != std::floor(v)) throw DocumentError(join(where, key), "must be an integer");
    return v;
  };
  if (doc.contains("max_iterations")) s.max_iterations = static_cast<int>(integer("max_iterations", 1, 10000));
  if (doc.contains("time_limit_s")) s.time_limit_s = require_number(doc["time_limit_s"], join(where, "time_limit_s"), 0.01, 3600, "s");
  if (doc.contains("multistart")) s.multistart = static_cast<int>(integer("multistart", 0, 64));
  if (doc.contains("seed")) s.seed = static_cast<std::uint64_t>(integer("seed", 0, 9007199254740991.0));
  if (doc.contains("ss_intervals")) {
    s.ss_intervals = static_cast<int>(integer("ss_intervals", 8, 128));
    if (s.ss_intervals % 2) throw DocumentError(join(where, "ss_intervals"), "must be even");
  }
  if (doc.contains("ds_intervals")) s.ds_intervals = static_cast<int>(integer("ds_intervals", 4, 64));
  if (doc.contains("verify_ss_intervals")) {
    s.verify_ss_intervals = static_cast<int>(integer("verify_ss_intervals", 16, 512));
    if (s.verify_ss_intervals % 2) throw DocumentError(join(where, "verify_ss_intervals"), "must be even");
  }
  if (doc.contains("verify_ds_intervals")) s.verify_ds_intervals = static_cast<int>(integer("verify_ds_intervals", 8, 512));
  if (doc.contains("friction_smoothing")) {
    const json& f = doc["friction_smoothing"];
    const std::string path = join(where, "friction_smoothing");
    if (!f.is_array() || f.empty() || f.size() > 8) throw DocumentError(path, "must be an array of 1 to 8 numbers");
    s.friction_smoothing.clear();
    for (size_t i = 0; i < f.size(); ++i)
      s.friction_smoothing.push_back(require_number(f[i], path + "[" + std::to_string(i) + "]", 0, 10, "rad/s"));
  }
  return s;
}

const char* transitions_name(Transitions t) { return t == Transitions::kSmooth ? "smooth" : "paper"; }

Transitions transitions_from_json(const json& doc, const std::string& path) {
  if (doc.is_string() && doc == "paper") return Transitions::kPaper;
  if (doc.is_string() && doc == "smooth") return Transitions::kSmooth;
  throw DocumentError(path, "must be \"paper\" or \"smooth\", got " + doc.dump());
}

json result_to_json(const OptimizeRequest& request, const OptimizeResult& result) {
  const GaitEvaluator ev(request.robot, request.limits, verification_settings(request));
  Evaluation e = ev.make_evaluation();
  ev.evaluate(result.parameters, e);
  json doc;
  doc["schema"] = kResultSchema;
  doc["speed"] = request.speed;
  doc["coulomb_friction"] = request.coulomb_friction;
  doc["transitions"] = transitions_name(request.transitions);
  doc["step_length"] = result.parameters[kStepLength];
  doc["single_support_duration"] = result.ss_duration;
  doc["double_support_duration"] = result.ds_duration;
  doc["criterion"] = result.criterion;
  doc["feasible"] = result.feasible;
  doc["defined"] = result.defined;
  doc["parameters"] = json::object();
  for (int i = 0; i < kParameterCount; ++i) doc["parameters"][kParameterNames[i]] = result.parameters[i];
  doc["constraints"] = constraints_to_json(ev, e);
  if (!result.limiting_constraint.empty()) doc["limiting_constraint"] = result.limiting_constraint;
  doc["solver"] = {{"algorithm", algorithm_name(result.algorithm)},
                   {"iterations", result.iterations},
                   {"evaluations", result.evaluations},
                   {"elapsed_s", result.elapsed_s},
                   {"status", status_name(result.status)},
                   {"options", solver_to_json(request.solver)}};
  doc["robot"] = robot_to_json(request.robot);
  doc["limits"] = limits_to_json(request.limits);
  return doc;
}

StoredGait result_from_json(const json& doc) {
  check_schema(doc, kResultSchema, "result");
  StoredGait g;
  g.request.speed = require_number(doc.at("speed"), "result.speed", 0, 100, "m/s");
  g.request.coulomb_friction = doc.value("coulomb_friction", true);
  if (doc.contains("transitions")) g.request.transitions = transitions_from_json(doc["transitions"], "result.transitions");
  g.request.robot = robot_from_json(doc.at("robot"), rabbit(), "result.robot");
  g.request.limits = limits_from_json(doc.at("limits"), default_limits(), "result.limits");
  if (doc.contains("solver") && doc["solver"].contains("options"))
    g.request.solver = solver_from_json(doc["solver"]["options"], SolverOptions{}, "result.solver.options");
  json params = doc.at("parameters");
  params["schema"] = kParametersSchema;
  g.result.parameters = parameters_from_json(params, "result.parameters");
  g.result.feasible = doc.value("feasible", false);
  g.result.defined = doc.value("defined", g.result.feasible);
  g.result.criterion = doc.value("criterion", 0.0);
  g.result.ss_duration = doc.value("single_support_duration", 0.0);
  g.result.ds_duration = doc.value("double_support_duration", 0.0);
  if (doc.contains("solver")) {
    g.result.status = parse_status(doc["solver"].value("status", "")).value_or(OptimizeStatus::kUndefined);
    g.result.algorithm = parse_algorithm(doc["solver"].value("algorithm", "")).value_or(Algorithm::kSlsqp);
  }
  return g;
}

Trajectory trajectory_of(const StoredGait& gait, int half_steps, double dt) {
  const GaitEvaluator ev(gait.request.robot, gait.request.limits, verification_settings(gait.request));
  return sample_trajectory(ev, gait.result.parameters, half_steps, dt);
}

json sweep_to_json(bool coulomb_friction, const std::vector<json>& results) {
  json doc;
  doc["schema"] = kSweepSchema;
  doc["coulomb_friction"] = coulomb_friction;
  doc["points"] = results;
  return doc;
}

std::string field_table_markdown() {
  std::ostringstream out;
  out << "| document | field | unit | default | range | meaning |\n|---|---|---|---|---|---|\n";
  Robot r = rabbit();
  for (const auto& f : robot_fields())
    out << "| robot | `" << f.path << "` | " << f.unit << " | " << number_text(f.get(r)) << " | ["
        << number_text(f.min) << ", " << number_text(f.max) << "] | " << f.description << " |\n";
  Limits l = default_limits();
  out << "| limits | `torque_template` | [rad/s, N m] | [[0, 140], [12, 140]] | rates from 0, increasing | "
         "motor template Γmax(|ω|) |\n";
  for (const auto& f : limit_fields())
    out << "| limits | `" << f.path << "` | " << f.unit << " | " << number_text(f.get(l)) << " | ["
        << number_text(f.min) << ", " << number_text(f.max) << "] | " << f.description << " |\n";
  return out.str();
}

json field_table_json() {
  json out = json::array();
  const auto add = [&out](const char* document, const auto& field, double value) {
    out.push_back({{"document", document}, {"path", field.path}, {"unit", field.unit}, {"default", value},
                   {"min", field.min}, {"max", field.max}, {"description", field.description}});
  };
  Robot r = rabbit();
  for (const auto& f : robot_fields()) add("robot", f, f.get(r));
  Limits l = default_limits();
  for (const auto& f : limit_fields()) add("limits", f, f.get(l));
  return out;
}

json default_torque_template_json() {
  json points = json::array();
  for (const auto& p : default_limits().torque_template) points.push_back({p[0], p[1]});
  return points;
}

std::string number_text(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

std::string exact_number_text(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

}  // namespace gaitsynth::io
