#include "render/sim_render.hpp"

#include "render/figure.hpp"
#include "render/image_codec.hpp"
#include "render/scene.hpp"
#include "render/style.hpp"

namespace gaitsynth::render {

nlohmann::json simulation_as_trajectory(const nlohmann::json& simulation) {
  if (!simulation.is_object() || simulation.value("schema", "") != "gaitsynth.simulation/1")
    throw FieldError("schema", "expected a gaitsynth.simulation/1 document");
  const auto field = [&](const char* name) -> const nlohmann::json& {
    const auto it = simulation.find(name);
    if (it == simulation.end()) throw FieldError(name, "is missing");
    return *it;
  };
  nlohmann::json t;
  t["schema"] = "gaitsynth.trajectory/1";
  t["speed"] = field("speed").value("measured", 0.0);
  // a fall before the first touch-down measured no step: draw with the plan's
  const double step = field("step_length").value("measured", 0.0);
  t["step_length"] = step > 0 ? step : field("step_length").value("planned", 0.3);
  t["half_steps"] = std::max(1, field("half_steps_completed").get<int>());
  t["samples"] = field("samples");
  return t;
}

std::vector<std::uint8_t> render_simulation_gif(const nlohmann::json& simulation,
                                                const nlohmann::json& planned_trajectory,
                                                const RenderOptions& options) {
  validate(options);
  const GaitScene walked = gait_scene_from_json(simulation_as_trajectory(simulation));
  // a phase boundary appears twice in a trajectory; summed durations can put the second copy one
  // rounding below the first: keep the times non-decreasing
  nlohmann::json plan = planned_trajectory;
  if (plan.contains("samples") && plan["samples"].is_array()) {
    double last = -1e300;
    for (auto& s : plan["samples"])
      if (s.is_object() && s.contains("t") && s["t"].is_number()) {
        if (s["t"].get<double>() < last) s["t"] = last;
        last = s["t"].get<double>();
      }
  }
  const GaitScene planned = gait_scene_from_json(plan);
  const std::vector<GifFrame> frames = gif_frames(walked, options);
  GifWriter writer(options.width, options.height);
  for (const GifFrame& f : frames) {
    DrawList list = draw_figure(walked, f.sample, options, thread_font());
    // the plan at the same instant, in the simulated figure's camera, translucent
    const FrameCamera camera = frame_camera(walked, f.sample, options.width, options.height);
    const GaitSample& p = planned.samples[nearest_sample_at(planned, walked.samples[f.sample].t)];
    const double r = 0.8 * style::link_radius(camera.scale);
    const Rgba ghost{90, 90, 90, 90};
    for (const std::size_t leg : {kLegB, kLegA}) {
      list.segment(camera.to_pixel(p.hip), camera.to_pixel(p.knees[leg]), r, ghost);
      list.segment(camera.to_pixel(p.knees[leg]), camera.to_pixel(p.feet[leg]), r, ghost);
    }
    list.segment(camera.to_pixel(p.hip), camera.to_pixel(p.torso_top), r, ghost);
    writer.add_frame(draw_image(list, options), f.delay_cs);
  }
  return writer.finish();
}

}  // namespace gaitsynth::render

#include "render/chart.hpp"

namespace gaitsynth::render {

namespace {

double number_of(const nlohmann::json& j, const char* key) {
  const auto it = j.find(key);
  return it != j.end() && it->is_number() ? it->get<double>() : 0.0;
}

// α̇ of a trajectory sample: the angular velocity of leg 1's tibia (the stance leg, in DS the front one)
double planned_alpha_dot(const nlohmann::json& s) {
  const std::string support = s.value("support", "a");
  std::string leg = support;
  if (support == "double") leg = s["feet"]["a"][0].get<double>() > s["feet"]["b"][0].get<double>() ? "a" : "b";
  return s["angular_velocities"][leg + "_tibia"].get<double>();
}

}  // namespace

const std::vector<std::string>& simulation_plot_names() {
  static const std::vector<std::string> names{"tracking", "limit-cycle"};
  return names;
}

std::vector<std::uint8_t> render_simulation_plot_png(const std::string& name, const nlohmann::json& simulation,
                                                     const nlohmann::json& planned_trajectory,
                                                     const RenderOptions& options) {
  validate(options);
  const nlohmann::json walk = simulation_as_trajectory(simulation);
  const nlohmann::json& samples = walk["samples"];
  if (!samples.is_array() || samples.size() < 2) throw FieldError("samples", "expected at least 2 samples");
  if (!planned_trajectory.is_object() || !planned_trajectory.contains("samples") ||
      !planned_trajectory["samples"].is_array() || planned_trajectory["samples"].empty())
    throw FieldError("planned.samples", "expected a gaitsynth.trajectory/1 document with samples");
  const nlohmann::json& plan = planned_trajectory["samples"];
  Chart chart;
  if (name == "tracking") {
    chart.title = "Tracking: simulated (solid) and planned (dashed)";
    chart.x_title = "time t (s)";
    chart.y_title = "angle (rad)";
    const double t_end = samples.back()["t"].get<double>();
    const char* joints[4] = {"a_hip", "a_knee", "b_hip", "b_knee"};
    const char* labels[4] = {"a hip", "a knee", "b hip", "b knee"};  // '_' is subscript markup
    for (int j = 0; j < 5; ++j) {
      ChartSeries sim, planned;
      sim.label = j < 4 ? std::string(labels[j]) : std::string("α");
      sim.colour = j < 4 ? style::kSeries[j] : style::kCom;
      planned.colour = style::mix(sim.colour, style::kBackground, 0.35);
      planned.dash = {5, 4};
      std::vector<Vec2> a, b;
      for (const auto& s : samples)
        a.push_back({s["t"].get<double>(), j < 4 ? s["joint_angles"][joints[j]].get<double>() : number_of(s, "alpha")});
      for (const auto& s : plan) {
        const double t = s["t"].get<double>();
        if (t > t_end) break;
        b.push_back({t, j < 4 ? s["joint_angles"][joints[j]].get<double>() : s["q"][0].get<double>()});
      }
      sim.parts = {a};
      planned.parts = {b};
      chart.series.push_back(planned);
      chart.series.push_back(sim);
    }
  } else if (name == "limit-cycle") {
    chart.title = "Limit cycle: α̇ against α";
    chart.x_title = "α (rad)";
    chart.y_title = "α̇ (rad/s)";
    ChartSeries planned, sim;
    planned.label = "planned";
    planned.colour = style::kTorso;
    planned.dash = {5, 4};
    planned.radius = 1.3;
    sim.label = "simulated";
    sim.colour = style::kLegA;
    // one part per phase: α jumps when the legs swap
    std::vector<Vec2> part;
    std::string support;
    for (const auto& s : samples) {
      if (s["support"] != support && !part.empty()) sim.parts.push_back(part), part.clear();
      support = s["support"];
      part.push_back({number_of(s, "alpha"), number_of(s, "alpha_dot")});
    }
    if (!part.empty()) sim.parts.push_back(part);
    part.clear();
    support.clear();
    int half_step = -1;
    for (const auto& s : plan) {  // one planned half step is the cycle
      const int k = s.value("half_step", 0);
      if (half_step >= 0 && k != half_step) break;
      half_step = k;
      if (s["support"] != support && !part.empty()) planned.parts.push_back(part), part.clear();
      support = s["support"];
      part.push_back({s["q"][0].get<double>(), planned_alpha_dot(s)});
    }
    if (!part.empty()) planned.parts.push_back(part);
    chart.series.push_back(sim);
    chart.series.push_back(planned);
  } else {
    throw FieldError("plot", "unknown simulation plot \"" + name + "\" (tracking, limit-cycle)");
  }
  const PlotAxes axes = layout_chart(chart, thread_font(), options.width, options.height);
  return encode_png(draw_image(draw_chart(chart, axes, thread_font(), options.width, options.height), options));
}

}  // namespace gaitsynth::render
