// What the renderer draws: a scene read from the JSON documents (docs/api.md §1), validated field by
// field, with nothing of the engine in it (docs/architecture.md §1). World frame as in docs/method.md §2: x forward, y up,
// ground y = 0, metres, radians, seconds, newtons.
#pragma once

#include <array>
#include <cstddef>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace gaitsynth::render {

// A document or option that fails validation. `field()` is the path of the offending value,
// e.g. "samples[12].feet.a" or "width"; what() reads "<field>: <reason>".
class FieldError : public std::invalid_argument {
 public:
  FieldError(const std::string& field, const std::string& reason)
      : std::invalid_argument(field + ": " + reason), field_(field) {}
  const std::string& field() const noexcept { return field_; }

 private:
  std::string field_;
};

struct Vec2 {
  double x = 0, y = 0;
};

// Which feet are on the ground.
enum class Support { a, b, both };
// Index 0 is leg `a`, 1 is leg `b`, in every per-leg array below.
constexpr std::size_t kLegA = 0, kLegB = 1;
// Motors, in the order of every per-motor array below.
constexpr std::array<const char*, 4> kMotorNames{"a_hip", "a_knee", "b_hip", "b_knee"};

// One sample of a trajectory document.
struct GaitSample {
  double t = 0;  // s
  Support support = Support::a;
  Vec2 hip, torso_top, com;               // m
  std::array<Vec2, 2> knees, feet;        // m, per leg
  std::array<Vec2, 2> reactions;          // N, ground on foot, per leg
  std::array<double, 4> joint_rates{};    // rad/s, per motor
  std::array<double, 4> motor_torques{};  // N·m, per motor
  std::array<double, 5> q{};              // [α, δ1..δ4], the paper's convention, rad

  bool on_ground(std::size_t leg) const {
    return support == Support::both || (leg == kLegA ? support == Support::a : support == Support::b);
  }
};

// One phase: a maximal run of samples with the same support.
struct GaitPhase {
  std::size_t first = 0, last = 0;  // sample indices, inclusive
  Support support = Support::a;
  int half_step = 0;  // 0-based; SS then DS make a half step
};

// Limits a gait is drawn against: the motor template of the torque/velocity plot, the minimum
// normal force line and the swing-clearance parabola. They come from the documents — the
// "limits" a trajectory carries, or a limits document given explicitly — never from a copy of
// the defaults here.
struct GaitLimits {
  std::vector<std::array<double, 2>> torque_template;  // [[ω rad/s, Γmax N·m]], ω from 0 increasing
  double max_joint_rate = std::numeric_limits<double>::quiet_NaN();    // rad/s
  double min_normal_force = std::numeric_limits<double>::quiet_NaN();  // N
  double swing_clearance = std::numeric_limits<double>::quiet_NaN();   // y_max, m
};

struct GaitScene {
  double speed = 0;        // m/s
  double step_length = 0;  // m
  double criterion = 0;    // C_Γ; NaN when the document has none
  int half_steps = 0;
  std::vector<GaitSample> samples;  // t non-decreasing; a phase boundary appears twice
  std::vector<GaitPhase> phases;
  std::optional<GaitLimits> limits;  // the document's "limits", when it has them

  double duration() const { return samples.back().t - samples.front().t; }
  const GaitPhase& phase_of(std::size_t sample) const;
};

// Reads and validates a `gaitsynth.trajectory/1` document. Throws FieldError naming the field.
GaitScene gait_scene_from_json(const nlohmann::json& trajectory);

// One point of a `gaitsynth.sweep/1` document.
struct SweepPoint {
  double speed = 0;  // m/s
  bool feasible = false;
  double criterion = 0;  // C_Γ; meaningful when feasible
};
struct SweepSeries {
  bool coulomb_friction = true;
  std::vector<SweepPoint> points;  // in speed order
};
// Reads one sweep document, or a JSON array of one or two (at most one per coulomb_friction value).
std::vector<SweepSeries> sweeps_from_json(const nlohmann::json& document);

// How frame k maps the world onto the image: a fixed scale for the whole trajectory, the hip at
// the horizontal centre, the ground at a fixed row. Pixels: x right, y down, continuous.
struct FrameCamera {
  double scale = 1;      // px per m
  double hip_x = 0;      // m, world x at the image's horizontal centre
  double center_px = 0;  // px
  double ground_px = 0;  // px, the row of y = 0
  Vec2 to_pixel(Vec2 p) const { return {center_px + (p.x - hip_x) * scale, ground_px - p.y * scale}; }
};
FrameCamera frame_camera(const GaitScene& scene, std::size_t frame, int width, int height);

}  // namespace gaitsynth::render
