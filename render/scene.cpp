#include "render/scene.hpp"

#include "render/render.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace gaitsynth::render {
namespace {

using nlohmann::json;

std::string type_name(const json& value) {
  if (value.is_number()) return "a number";
  if (value.is_string()) return "a string";
  if (value.is_boolean()) return "a boolean";
  if (value.is_array()) return "an array";
  if (value.is_object()) return "an object";
  return "null";
}

// The value at `key` of `object`, which must exist.
const json& member(const json& object, const std::string& path, const char* key) {
  const auto it = object.find(key);
  if (it == object.end()) throw FieldError(path.empty() ? key : path + "." + key, "missing");
  return *it;
}

std::string child(const std::string& path, const char* key) { return path.empty() ? key : path + "." + key; }

double number(const json& value, const std::string& path) {
  if (!value.is_number()) throw FieldError(path, "expected a number, got " + type_name(value));
  const double x = value.get<double>();
  if (!std::isfinite(x)) throw FieldError(path, "not a finite number");
  return x;
}

double number_at(const json& object, const std::string& path, const char* key) {
  return number(member(object, path, key), child(path, key));
}

Vec2 point(const json& value, const std::string& path) {
  if (!value.is_array() || value.size() != 2)
    throw FieldError(path, "expected an array of 2 numbers, got " +
                               (value.is_array() ? "an array of " + std::to_string(value.size()) : type_name(value)));
  return {number(value[0], path + "[0]"), number(value[1], path + "[1]")};
}

Vec2 point_at(const json& object, const std::string& path, const char* key) {
  return point(member(object, path, key), child(path, key));
}

const json& object_at(const json& object, const std::string& path, const char* key) {
  const json& value = member(object, path, key);
  if (!value.is_object()) throw FieldError(child(path, key), "expected an object, got " + type_name(value));
  return value;
}

std::array<Vec2, 2> per_leg(const json& object, const std::string& path, const char* key) {
  const json& legs = object_at(object, path, key);
  const std::string p = child(path, key);
  return {point_at(legs, p, "a"), point_at(legs, p, "b")};
}

std::array<double, 4> per_motor(const json& object, const std::string& path, const char* key) {
  const json& motors = object_at(object, path, key);
  const std::string p = child(path, key);
  std::array<double, 4> out{};
  for (std::size_t i = 0; i < kMotorNames.size(); ++i) out[i] = number_at(motors, p, kMotorNames[i]);
  return out;
}

void expect_schema(const json& document, const std::string& path, const char* schema) {
  if (!document.is_object())
    throw FieldError(path.empty() ? "document" : path, "expected an object, got " + type_name(document));
  const json& value = member(document, path, "schema");
  if (!value.is_string() || value.get<std::string>() != schema)
    throw FieldError(child(path, "schema"),
                     std::string("expected \"") + schema + "\", got " +
                         (value.is_string() ? "\"" + value.get<std::string>() + "\"" : type_name(value)));
}

GaitSample sample_from_json(const json& s, const std::string& path) {
  if (!s.is_object()) throw FieldError(path, "expected an object, got " + type_name(s));
  GaitSample out;
  out.t = number_at(s, path, "t");
  const json& support = member(s, path, "support");
  const std::string label = support.is_string() ? support.get<std::string>() : std::string();
  if (label == "a")
    out.support = Support::a;
  else if (label == "b")
    out.support = Support::b;
  else if (label == "double")
    out.support = Support::both;
  else
    throw FieldError(child(path, "support"), "expected \"a\", \"b\" or \"double\"");
  out.hip = point_at(s, path, "hip");
  out.torso_top = point_at(s, path, "torso_top");
  out.com = point_at(s, path, "com");
  out.knees = per_leg(s, path, "knees");
  out.feet = per_leg(s, path, "feet");
  out.reactions = per_leg(s, path, "reactions");
  out.joint_rates = per_motor(s, path, "joint_rates");
  out.motor_torques = per_motor(s, path, "motor_torques");
  const json& q = member(s, path, "q");
  if (!q.is_array() || q.size() != 5)
    throw FieldError(child(path, "q"), "expected an array of 5 numbers [α, δ1, δ2, δ3, δ4]");
  for (std::size_t i = 0; i < 5; ++i) out.q[i] = number(q[i], child(path, "q") + "[" + std::to_string(i) + "]");
  return out;
}

}  // namespace

const GaitPhase& GaitScene::phase_of(std::size_t sample) const {
  const auto it = std::upper_bound(phases.begin(), phases.end(), sample,
                                   [](std::size_t k, const GaitPhase& p) { return k < p.first; });
  return *(it - 1);
}

GaitScene gait_scene_from_json(const json& document) {
  expect_schema(document, "", "gaitsynth.trajectory/1");
  GaitScene scene;
  scene.speed = number_at(document, "", "speed");
  scene.step_length = number_at(document, "", "step_length");
  if (scene.step_length <= 0) throw FieldError("step_length", "must be positive");
  const auto criterion = document.find("criterion");
  scene.criterion = (criterion != document.end() && criterion->is_number()) ? criterion->get<double>()
                                                                            : std::numeric_limits<double>::quiet_NaN();
  const json& samples = member(document, "", "samples");
  if (!samples.is_array()) throw FieldError("samples", "expected an array, got " + type_name(samples));
  if (samples.size() < 2)
    throw FieldError("samples", "expected at least 2 samples, got " + std::to_string(samples.size()));
  scene.samples.reserve(samples.size());
  for (std::size_t k = 0; k < samples.size(); ++k) {
    const std::string path = "samples[" + std::to_string(k) + "]";
    scene.samples.push_back(sample_from_json(samples[k], path));
    if (k > 0 && scene.samples[k].t < scene.samples[k - 1].t)
      throw FieldError(path + ".t", "time goes backwards (" + std::to_string(scene.samples[k].t) + " after " +
                                        std::to_string(scene.samples[k - 1].t) + ")");
  }
  if (!(scene.duration() > 0)) throw FieldError("samples", "the trajectory has zero duration");
  if (document.contains("limits")) scene.limits = gait_limits_from_json(document["limits"]);

  // phases: maximal runs of equal support; SS then DS is one half step
  int single_supports = 0;
  for (std::size_t k = 0; k < scene.samples.size(); ++k) {
    const Support s = scene.samples[k].support;
    if (scene.phases.empty() || scene.phases.back().support != s) {
      if (s != Support::both) ++single_supports;
      scene.phases.push_back({k, k, s, std::max(0, single_supports - 1)});
    }
    scene.phases.back().last = k;
  }
  scene.half_steps = std::max(1, single_supports);
  return scene;
}

std::vector<SweepSeries> sweeps_from_json(const json& document) {
  std::vector<const json*> documents;
  std::vector<std::string> paths;
  if (document.is_array()) {
    if (document.empty() || document.size() > 2)
      throw FieldError("sweeps", "expected one or two sweep documents, got " + std::to_string(document.size()));
    for (std::size_t i = 0; i < document.size(); ++i) {
      documents.push_back(&document[i]);
      paths.push_back("sweeps[" + std::to_string(i) + "]");
    }
  } else {
    documents.push_back(&document);
    paths.push_back("");
  }
  std::vector<SweepSeries> out;
  for (std::size_t i = 0; i < documents.size(); ++i) {
    const json& doc = *documents[i];
    const std::string& path = paths[i];
    expect_schema(doc, path, "gaitsynth.sweep/1");
    SweepSeries series;
    const json& coulomb = member(doc, path, "coulomb_friction");
    if (!coulomb.is_boolean())
      throw FieldError(child(path, "coulomb_friction"), "expected a boolean, got " + type_name(coulomb));
    series.coulomb_friction = coulomb.get<bool>();
    for (const SweepSeries& other : out)
      if (other.coulomb_friction == series.coulomb_friction)
        throw FieldError(child(path, "coulomb_friction"), std::string("two sweeps both with coulomb_friction = ") +
                                                              (series.coulomb_friction ? "true" : "false"));
    const json& points = member(doc, path, "points");
    if (!points.is_array()) throw FieldError(child(path, "points"), "expected an array, got " + type_name(points));
    for (std::size_t k = 0; k < points.size(); ++k) {
      const std::string p = child(path, "points") + "[" + std::to_string(k) + "]";
      const json& point = points[k];
      if (!point.is_object()) throw FieldError(p, "expected an object, got " + type_name(point));
      SweepPoint sp;
      sp.speed = number_at(point, p, "speed");
      const json& feasible = member(point, p, "feasible");
      if (!feasible.is_boolean()) throw FieldError(p + ".feasible", "expected a boolean, got " + type_name(feasible));
      sp.feasible = feasible.get<bool>();
      if (sp.feasible) sp.criterion = number_at(point, p, "criterion");
      if (!series.points.empty() && sp.speed < series.points.back().speed)
        throw FieldError(p + ".speed", "points are not in speed order");
      series.points.push_back(sp);
    }
    out.push_back(std::move(series));
  }
  return out;
}

FrameCamera frame_camera(const GaitScene& scene, std::size_t frame, int width, int height) {
  // one scale for the whole trajectory: the tallest and widest pose must fit
  double max_y = 0, max_dx = 0;
  for (const GaitSample& s : scene.samples) {
    for (const Vec2& p : {s.hip, s.torso_top, s.com, s.knees[0], s.knees[1], s.feet[0], s.feet[1]}) {
      max_y = std::max(max_y, p.y);
      max_dx = std::max(max_dx, std::abs(p.x - s.hip.x));
    }
  }
  const double margin = 0.05;  // m, around the figure (link thickness, joint discs)
  FrameCamera camera;
  camera.center_px = 0.5 * width;
  camera.ground_px = 0.86 * height;
  const double top_px = 0.13 * height;  // the text band stays clear
  const double by_height = (camera.ground_px - top_px) / (max_y + margin);
  const double by_width = (0.5 * width - 0.02 * width) / (max_dx + margin);
  camera.scale = std::min(by_height, by_width);
  camera.hip_x = scene.samples.at(frame).hip.x;
  return camera;
}

}  // namespace gaitsynth::render
