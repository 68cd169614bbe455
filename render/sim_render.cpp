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
