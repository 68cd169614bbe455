#include "sim/simulation_io.hpp"

#include <cmath>
#include <cstdio>

namespace gaitsynth::sim {

namespace {

using io::json;

const char* const kLinks[5] = {"torso", "a_femur", "b_femur", "a_tibia", "b_tibia"};
const char* const kJoints[4] = {"a_hip", "a_knee", "b_hip", "b_knee"};

json vec(const Eigen::Vector2d& v) { return json::array({v[0], v[1]}); }

const char* support_name(Support s) { return s == Support::kLegA ? "a" : (s == Support::kLegB ? "b" : "double"); }

json sample_json(const SimulationSample& s) {
  json j;
  j["t"] = s.t;
  j["support"] = support_name(s.support);
  j["half_step"] = s.half_step;
  j["hip"] = vec(s.hip);
  j["knees"] = {{"a", vec(s.knee_a)}, {"b", vec(s.knee_b)}};
  j["feet"] = {{"a", vec(s.foot_a)}, {"b", vec(s.foot_b)}};
  j["torso_top"] = vec(s.torso_top);
  j["com"] = vec(s.com);
  for (int i = 0; i < 5; ++i) j["angles"][kLinks[i]] = s.angles[i];
  for (int i = 0; i < 4; ++i) {
    j["joint_angles"][kJoints[i]] = s.joint_angles[i];
    j["reference_joint_angles"][kJoints[i]] = s.reference_joint_angles[i];
    j["motor_torques"][kJoints[i]] = s.motor_torques[i];
    j["joint_rates"][kJoints[i]] = s.joint_rates[i];
  }
  j["q"] = s.q;
  j["reactions"] = {{"a", vec(s.reaction_a)}, {"b", vec(s.reaction_b)}};
  j["alpha"] = s.alpha;
  j["alpha_dot"] = s.alpha_dot;
  return j;
}

double number(const json& doc, const std::string& path, double lo, double hi) {
  return io::require_number(doc, path, lo, hi);
}

}  // namespace

json settings_to_json(const SimulationSettings& s) {
  json j;
  j["half_steps"] = s.half_steps;
  j["max_time"] = s.max_time;
  j["timestep"] = s.timestep;
  j["gains"] = {{"single_support", {{"kp", s.ss_gains.kp}, {"kd", s.ss_gains.kd}}},
                {"double_support", {{"kp", s.ds_gains.kp}, {"kd", s.ds_gains.kd}}}};
  for (int i = 0; i < 5; ++i) j["mass_scale"][kLinks[i]] = s.plant.mass_scale[i];
  j["torso_mass_add"] = s.plant.torso_mass_add;
  j["friction"] = s.plant.friction_coefficient >= 0 ? json(s.plant.friction_coefficient) : json(nullptr);
  j["slope"] = s.plant.slope;
  j["initial_alpha_dot_error"] = s.initial_alpha_dot_error;
  j["pushes"] = json::array();
  for (const Push& p : s.pushes) j["pushes"].push_back({{"impulse", p.impulse}, {"time", p.time}});
  j["sample_dt"] = s.sample_dt;
  j["speed_regulation_gain"] = s.speed_regulation_gain;
  j["double_support_control"] = s.ds_computed_torque ? "computed_torque" : "pd";
  j["double_support_duration"] = s.adapt_ds_duration ? "adapted" : "planned";
  j["fall"] = {{"min_hip_height", s.min_hip_height},
               {"max_torso_lean", s.max_torso_lean},
               {"max_foot_slip", s.max_foot_slip},
               {"max_ss_duration_ratio", s.max_ss_duration_ratio}};
  return j;
}

SimulationSettings settings_from_json(const json& doc, const SimulationSettings& base, const std::string& where) {
  auto at = [&where](const std::string& f) { return where.empty() ? f : where + "." + f; };
  if (!doc.is_object()) throw io::DocumentError(where, "must be an object");
  io::reject_unknown_fields(doc,
                            {"half_steps", "max_time", "timestep", "gains", "mass_scale", "torso_mass_add", "friction",
                             "slope", "initial_alpha_dot_error", "pushes", "push", "sample_dt", "fall",
                             "speed_regulation_gain", "double_support_control", "double_support_duration"},
                            where);
  SimulationSettings s = base;
  if (doc.contains("half_steps")) {
    const json& h = doc["half_steps"];
    if (!h.is_number_integer() || h.get<long>() < 1 || h.get<long>() > 200)
      throw io::DocumentError(at("half_steps"), "must be an integer in [1, 200]");
    s.half_steps = h.get<int>();
  }
  if (doc.contains("max_time")) s.max_time = number(doc["max_time"], at("max_time"), 0.01, 300);
  if (doc.contains("timestep")) s.timestep = number(doc["timestep"], at("timestep"), 1e-5, 0.001);
  if (doc.contains("gains")) {
    const json& g = doc["gains"];
    if (!g.is_object()) throw io::DocumentError(at("gains"), "must be an object");
    io::reject_unknown_fields(g, {"single_support", "double_support"}, at("gains"));
    for (const char* phase : {"single_support", "double_support"}) {
      if (!g.contains(phase)) continue;
      const json& p = g[phase];
      const std::string w = at(std::string("gains.") + phase);
      if (!p.is_object()) throw io::DocumentError(w, "must be an object");
      io::reject_unknown_fields(p, {"kp", "kd"}, w);
      Gains& target = std::string(phase) == "single_support" ? s.ss_gains : s.ds_gains;
      if (p.contains("kp")) target.kp = number(p["kp"], w + ".kp", 0, 1e5);
      if (p.contains("kd")) target.kd = number(p["kd"], w + ".kd", 0, 1e4);
    }
  }
  if (doc.contains("mass_scale")) {
    const json& ms = doc["mass_scale"];
    if (ms.is_number()) {
      const double v = number(ms, at("mass_scale"), 0.1, 10);
      s.plant.mass_scale.fill(v);
    } else if (ms.is_object()) {
      io::reject_unknown_fields(ms, {"torso", "a_femur", "b_femur", "a_tibia", "b_tibia"}, at("mass_scale"));
      for (int i = 0; i < 5; ++i)
        if (ms.contains(kLinks[i])) s.plant.mass_scale[i] = number(ms[kLinks[i]], at("mass_scale.") + kLinks[i], 0.1, 10);
    } else {
      throw io::DocumentError(at("mass_scale"), "must be a number or an object keyed by link");
    }
  }
  if (doc.contains("torso_mass_add")) s.plant.torso_mass_add = number(doc["torso_mass_add"], at("torso_mass_add"), 0, 100);
  if (doc.contains("friction") && !doc["friction"].is_null())
    s.plant.friction_coefficient = number(doc["friction"], at("friction"), 0.01, 10);
  if (doc.contains("slope")) s.plant.slope = number(doc["slope"], at("slope"), -0.3, 0.3);
  if (doc.contains("initial_alpha_dot_error"))
    s.initial_alpha_dot_error = number(doc["initial_alpha_dot_error"], at("initial_alpha_dot_error"), -5, 5);
  auto push_of = [&](const json& p, const std::string& w) {
    if (!p.is_object()) throw io::DocumentError(w, "must be an object {impulse, time}");
    io::reject_unknown_fields(p, {"impulse", "time"}, w);
    if (!p.contains("impulse")) throw io::DocumentError(w + ".impulse", "is required");
    if (!p.contains("time")) throw io::DocumentError(w + ".time", "is required");
    return Push{number(p["impulse"], w + ".impulse", -500, 500), number(p["time"], w + ".time", 0, 300)};
  };
  if (doc.contains("push")) s.pushes = {push_of(doc["push"], at("push"))};
  if (doc.contains("pushes")) {
    if (!doc["pushes"].is_array() || doc["pushes"].size() > 16)
      throw io::DocumentError(at("pushes"), "must be an array of at most 16 pushes");
    s.pushes.clear();
    for (size_t i = 0; i < doc["pushes"].size(); ++i)
      s.pushes.push_back(push_of(doc["pushes"][i], at("pushes[" + std::to_string(i) + "]")));
  }
  if (doc.contains("double_support_control")) {
    const json& c = doc["double_support_control"];
    if (!c.is_string() || (c != "pd" && c != "computed_torque"))
      throw io::DocumentError(at("double_support_control"), "must be \"pd\" or \"computed_torque\"");
    s.ds_computed_torque = c == "computed_torque";
  }
  if (doc.contains("double_support_duration")) {
    const json& c = doc["double_support_duration"];
    if (!c.is_string() || (c != "adapted" && c != "planned"))
      throw io::DocumentError(at("double_support_duration"), "must be \"adapted\" or \"planned\"");
    s.adapt_ds_duration = c == "adapted";
  }
  if (doc.contains("speed_regulation_gain"))
    s.speed_regulation_gain = number(doc["speed_regulation_gain"], at("speed_regulation_gain"), 0, 2);
  if (doc.contains("sample_dt")) s.sample_dt = number(doc["sample_dt"], at("sample_dt"), 0.001, 1);
  if (doc.contains("fall")) {
    const json& f = doc["fall"];
    const std::string w = at("fall");
    if (!f.is_object()) throw io::DocumentError(w, "must be an object");
    io::reject_unknown_fields(f, {"min_hip_height", "max_torso_lean", "max_foot_slip", "max_ss_duration_ratio"}, w);
    if (f.contains("min_hip_height")) s.min_hip_height = number(f["min_hip_height"], w + ".min_hip_height", 0, 10);
    if (f.contains("max_torso_lean")) s.max_torso_lean = number(f["max_torso_lean"], w + ".max_torso_lean", 0.01, 3.14);
    if (f.contains("max_foot_slip")) s.max_foot_slip = number(f["max_foot_slip"], w + ".max_foot_slip", 1e-4, 1);
    if (f.contains("max_ss_duration_ratio"))
      s.max_ss_duration_ratio = number(f["max_ss_duration_ratio"], w + ".max_ss_duration_ratio", 1, 100);
  }
  for (const Push& p : s.pushes)
    if (p.time > s.max_time) throw io::DocumentError(at("push.time"), "is after max_time");
  return s;
}

json report_to_json(const SimulationReport& r, const SimulationSettings& settings, bool with_samples) {
  json j;
  j["schema"] = kSimulationSchema;
  j["walked"] = r.walked;
  j["fell"] = r.fell;
  j["cancelled"] = r.cancelled;
  if (r.fell) j["fall"] = {{"reason", r.fall_reason}, {"detail", r.fall_detail}, {"time", r.fall_time}};
  else j["fall"] = nullptr;
  char verdict[200];
  if (r.fell)
    std::snprintf(verdict, sizeof verdict, "falls at %.2f s: %s", r.fall_time, r.fall_detail.c_str());
  else
    std::snprintf(verdict, sizeof verdict, "walks %d half steps at %.3f m/s", r.half_steps_completed, r.average_speed);
  j["verdict"] = verdict;
  j["half_steps_requested"] = r.half_steps_requested;
  j["half_steps_completed"] = r.half_steps_completed;
  j["simulated_time"] = r.simulated_time;
  j["physics_steps"] = r.steps;
  j["speed"] = {{"measured", r.average_speed}, {"planned", r.planned_speed}};
  j["step_length"] = {{"measured", r.step_length}, {"planned", r.planned_step_length}};
  j["poincare"] = {{"alpha_dot_at_single_support_start", r.poincare},
                   {"zero_dynamics_alpha_dot_at_single_support_start", r.poincare_zero_dynamics},
                   {"planned", r.planned_alpha_dot},
                   {"settled", r.poincare_settled}};
  j["tracking_error"] = {{"rms", r.tracking_rms}, {"peak", r.tracking_peak}};
  j["torque"] = {{"peak", r.peak_torque}, {"saturated_share", r.saturated_share}};
  j["contact"] = {{"friction_ratio", r.friction_ratio}, {"min_normal_force", r.min_normal_force}};
  j["criterion"] = {{"measured", r.criterion}, {"planned", r.planned_criterion}};
  j["settings"] = settings_to_json(settings);
  j["samples"] = json::array();
  if (with_samples)
    for (const SimulationSample& s : r.samples) j["samples"].push_back(sample_json(s));
  return j;
}

json simulated_trajectory_json(const json& sim) {
  json t;
  t["schema"] = io::kTrajectorySchema;
  t["speed"] = sim.at("speed").at("measured");
  t["step_length"] = sim.at("step_length").at("measured");
  t["half_steps"] = sim.at("half_steps_completed");
  t["samples"] = sim.at("samples");
  return t;
}

}  // namespace gaitsynth::sim
