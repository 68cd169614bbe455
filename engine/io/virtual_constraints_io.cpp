#include "engine/io/virtual_constraints_io.hpp"

namespace gaitsynth::io {

namespace {

const char* const kSsJoints[4] = {"stance_knee", "stance_hip", "swing_hip", "swing_knee"};
const char* const kDsJoints[4] = {"front_knee", "front_hip", "rear_hip", "rear_knee"};

json polynomial_json(const PhasePolynomial& p) {
  return {{"alpha_coefficients", p.alpha_coefficients()},
          {"s_coefficients", p.s_coefficients},
          {"bezier", p.bezier()}};
}

json table_json(const std::vector<PhaseTableRow>& rows, const char* const names[4]) {
  json t = {{"t", json::array()}, {"alpha", json::array()}, {"alpha_dot", json::array()}};
  json torques = json::object();
  for (int j = 0; j < 4; ++j) torques[names[j]] = json::array();
  for (const PhaseTableRow& r : rows) {
    t["t"].push_back(r.t);
    t["alpha"].push_back(r.alpha);
    t["alpha_dot"].push_back(r.alpha_dot);
    for (int j = 0; j < 4; ++j) torques[names[j]].push_back(r.motor_torque[j]);
  }
  t["motor_torques"] = torques;
  return t;
}

}  // namespace

json virtual_constraints_to_json(const VirtualConstraints& vc) {
  json doc;
  doc["schema"] = kVirtualConstraintsSchema;
  doc["phase_variable"] =
      "alpha: absolute angle of the stance tibia from the foot to the knee, counterclockwise from +x (rad); "
      "s = (alpha - alpha_range[0]) / (alpha_range[1] - alpha_range[0])";
  doc["speed"] = vc.speed;
  doc["step_length"] = vc.step_length;
  doc["single_support_duration"] = vc.ss_duration;
  doc["double_support_duration"] = vc.ds_duration;
  json ss;
  ss["alpha_range"] = {vc.ss_alpha_start, vc.ss_alpha_end};
  ss["alpha_dot_range"] = {vc.ss_alpha_dot_start, vc.ss_alpha_dot_end};
  ss["degree"] = static_cast<int>(vc.ss[0].s_coefficients.size()) - 1;
  for (int j = 0; j < 4; ++j) ss["joints"][kSsJoints[j]] = polynomial_json(vc.ss[j]);
  ss["table"] = table_json(vc.ss_table, kSsJoints);
  json ds;
  ds["alpha_range"] = {vc.ds_alpha_start, vc.ds_alpha_end};
  ds["alpha_dot_range"] = {vc.ds_alpha_dot_start, vc.ds_alpha_dot_end};
  ds["degree"] = static_cast<int>(vc.ds[0].s_coefficients.size()) - 1;
  ds["joints"]["front_knee"] = polynomial_json(vc.ds[0]);
  ds["joints"]["front_hip"] = polynomial_json(vc.ds[1]);
  ds["rear_leg"] = {{"closure", "rear foot at (-step_length, 0) from the front foot, knee on the +x side of the hip-foot line"},
                    {"femur_length", vc.femur_length},
                    {"tibia_length", vc.tibia_length}};
  ds["alpha_of_time"] = {{"tau", "t / double_support_duration"}, {"coefficients", vc.ds_alpha_of_time}};
  ds["table"] = table_json(vc.ds_table, kDsJoints);
  doc["single_support"] = ss;
  doc["double_support"] = ds;
  return doc;
}

VirtualConstraints virtual_constraints_of(const StoredGait& gait, double table_dt) {
  const GaitEvaluator ev(gait.request.robot, gait.request.limits, verification_settings(gait.request));
  return virtual_constraints(ev, gait.result.parameters, table_dt);
}

}  // namespace gaitsynth::io
