#include "render/render.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <mutex>
#include <optional>

#include <fmt/format.h>

#include "render/chart.hpp"
#include "render/figure.hpp"
#include "render/gl_renderer.hpp"
#include "render/image_codec.hpp"
#include "render/plots.hpp"
#include "render/text.hpp"

namespace gaitsynth::render {
namespace {

// What each rendering thread owns: its font and one renderer (GL context) per backend, made on
// first use and destroyed when the thread ends.
struct ThreadResources {
  std::optional<Font> font;
  std::unique_ptr<GlRenderer> renderers[2];

  Font& get_font() {
    if (!font) font.emplace();
    return *font;
  }
  GlRenderer& renderer(Backend backend) {
    auto& slot = renderers[backend == Backend::egl ? 1 : 0];
    if (!slot) {
      // contexts are created one at a time (cheap, once per thread): the libraries' one-time
      // initialization then never races, whatever their own locking
      static std::mutex creation;
      const std::lock_guard<std::mutex> lock(creation);
      slot = std::make_unique<GlRenderer>(backend == Backend::egl ? make_egl_context() : make_osmesa_context());
    }
    return *slot;
  }
};

ThreadResources& resources() {
  thread_local ThreadResources r;
  return r;
}

Image draw(const DrawList& list, const RenderOptions& options) {
  ThreadResources& r = resources();
  return r.renderer(options.backend).render(list, r.get_font());
}

void check_frame(const GaitScene& scene, std::size_t frame) {
  if (frame >= scene.samples.size())
    throw FieldError("frame",
                     std::to_string(frame) + " is out of range [0, " + std::to_string(scene.samples.size() - 1) + "]");
}

// The sample nearest in time to t (the later one of a phase boundary's pair).
std::size_t nearest_sample(const GaitScene& scene, double t) {
  const auto& s = scene.samples;
  const auto it = std::lower_bound(s.begin(), s.end(), t, [](const GaitSample& a, double v) { return a.t < v; });
  if (it == s.begin()) return 0;
  if (it == s.end()) return s.size() - 1;
  const std::size_t k = static_cast<std::size_t>(it - s.begin());
  return (t - s[k - 1].t < s[k].t - t) ? k - 1 : k;
}

}  // namespace

// --- backends ------------------------------------------------------------------------------------

std::string_view backend_name(Backend backend) { return backend == Backend::egl ? "egl" : "osmesa"; }

Backend parse_backend(std::string_view name) {
  if (name == "osmesa") return Backend::osmesa;
  if (name == "egl") return Backend::egl;
  throw FieldError("backend", "expected \"osmesa\" or \"egl\", got \"" + std::string(name) + "\"");
}

bool backend_available(Backend backend, std::string* reason) {
  try {
    resources().renderer(backend);
    return true;
  } catch (const std::exception& e) {
    if (reason) *reason = e.what();
    return false;
  }
}

std::string backend_description(Backend backend) { return resources().renderer(backend).description(); }

// --- options -------------------------------------------------------------------------------------

const std::vector<OptionField>& option_fields() {
  static const std::vector<OptionField> fields{
      {"width", "px", kMinImageSize, kMaxImageSize, "image width"},
      {"height", "px", kMinImageSize, kMaxImageSize, "image height"},
      {"frame_interval", "s", 0.02, 1.0, "time between GIF frames (GIF delays are in 1/100 s, at least 2)"},
  };
  return fields;
}

void validate(const RenderOptions& options) {
  const double values[] = {static_cast<double>(options.width), static_cast<double>(options.height),
                           options.frame_interval};
  const auto& fields = option_fields();
  for (std::size_t i = 0; i < fields.size(); ++i) {
    const OptionField& f = fields[i];
    if (!(values[i] >= f.min && values[i] <= f.max))
      throw FieldError(std::string(f.name),
                       fmt::format("{:g} is out of range [{:g}, {:g}] {}", values[i], f.min, f.max, f.unit));
  }
  const long long pixels = static_cast<long long>(options.width) * options.height;
  if (pixels > kMaxImagePixels)
    throw FieldError("width", std::to_string(options.width) + "x" + std::to_string(options.height) + " is " +
                                  std::to_string(pixels) + " pixels, more than the limit of " +
                                  std::to_string(kMaxImagePixels));
  if (options.limits) validate(*options.limits);
}

void validate(const GaitLimits& l) {
  if (l.torque_template.empty()) throw FieldError("limits.torque_template", "expected at least one [ω, Γmax] point");
  if (l.torque_template.front()[0] != 0.0)
    throw FieldError("limits.torque_template[0]", "the first point must be at ω = 0");
  for (std::size_t i = 0; i < l.torque_template.size(); ++i) {
    const auto& p = l.torque_template[i];
    const std::string path = "limits.torque_template[" + std::to_string(i) + "]";
    if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || p[1] <= 0)
      throw FieldError(path, "expected finite ω and Γmax > 0");
    if (i > 0 && !(p[0] > l.torque_template[i - 1][0])) throw FieldError(path, "ω must increase");
  }
  if (!(l.max_joint_rate > 0 && std::isfinite(l.max_joint_rate)))
    throw FieldError("limits.max_joint_rate", "must be positive");
  if (!(l.min_normal_force >= 0 && std::isfinite(l.min_normal_force)))
    throw FieldError("limits.min_normal_force", "must be ≥ 0");
  if (!(l.swing_clearance >= 0 && std::isfinite(l.swing_clearance)))
    throw FieldError("limits.swing_clearance", "must be ≥ 0");
}

GaitLimits gait_limits_from_json(const nlohmann::json& document, const GaitLimits& base) {
  const nlohmann::json* doc = &document;
  const std::string schema = document.is_object() ? document.value("schema", "") : "";
  if (schema == "gaitsynth.result/1" || schema == "gaitsynth.trajectory/1") {
    if (!document.contains("limits")) throw FieldError("limits", "the " + schema + " document has no limits");
    doc = &document["limits"];
  }
  if (!doc->is_object()) throw FieldError("limits", "expected an object");
  GaitLimits out = base;
  const auto number = [&](const char* key, double& value) {
    const auto it = doc->find(key);
    if (it == doc->end()) return;
    if (!it->is_number()) throw FieldError(std::string("limits.") + key, "expected a number");
    value = it->get<double>();
  };
  number("max_joint_rate", out.max_joint_rate);
  number("min_normal_force", out.min_normal_force);
  number("swing_clearance", out.swing_clearance);
  if (const auto it = doc->find("torque_template"); it != doc->end()) {
    if (!it->is_array()) throw FieldError("limits.torque_template", "expected an array of [ω, Γmax] pairs");
    out.torque_template.clear();
    for (std::size_t i = 0; i < it->size(); ++i) {
      const nlohmann::json& p = (*it)[i];
      if (!p.is_array() || p.size() != 2 || !p[0].is_number() || !p[1].is_number())
        throw FieldError("limits.torque_template[" + std::to_string(i) + "]", "expected [ω, Γmax]");
      out.torque_template.push_back({p[0].get<double>(), p[1].get<double>()});
    }
  }
  validate(out);
  return out;
}

// --- for the other drawings of this layer (sim_render.cpp) ------------------------------------------

Image draw_image(const DrawList& list, const RenderOptions& options) { return draw(list, options); }
Font& thread_font() { return resources().get_font(); }
std::size_t nearest_sample_at(const GaitScene& scene, double t) { return nearest_sample(scene, t); }

// --- frames --------------------------------------------------------------------------------------

std::size_t frame_count(const nlohmann::json& trajectory) { return gait_scene_from_json(trajectory).samples.size(); }

Image render_frame(const GaitScene& scene, std::size_t frame, const RenderOptions& options) {
  validate(options);
  check_frame(scene, frame);
  ThreadResources& r = resources();
  return draw(draw_figure(scene, frame, options, r.get_font()), options);
}

std::vector<std::uint8_t> render_frame_png(const GaitScene& scene, std::size_t frame, const RenderOptions& options) {
  return encode_png(render_frame(scene, frame, options));
}

std::vector<std::uint8_t> render_frame_png(const nlohmann::json& trajectory, std::size_t frame,
                                           const RenderOptions& options) {
  validate(options);
  return render_frame_png(gait_scene_from_json(trajectory), frame, options);
}

// --- animation -------------------------------------------------------------------------------------

std::vector<GifFrame> gif_frames(const GaitScene& scene, const RenderOptions& options) {
  validate(options);
  // N frames evenly over the duration T, T/N ≈ frame_interval and ≥ 0.02 s; the delays are the
  // differences of the rounded instants, so they sum to T (in 1/100 s) and each is ≥ 2
  const double duration = scene.duration();
  std::size_t n = std::max<std::size_t>(1, static_cast<std::size_t>(std::lround(duration / options.frame_interval)));
  while (n > 1 && duration / n < 0.02) --n;
  if (n > kMaxGifFrames)
    throw FieldError("frames", "the animation needs " + std::to_string(n) + " frames, more than the limit of " +
                                   std::to_string(kMaxGifFrames) + " (raise frame_interval or shorten the trajectory)");
  const long long pixels = static_cast<long long>(options.width) * options.height * static_cast<long long>(n);
  if (pixels > kMaxGifPixels)
    throw FieldError("frames", std::to_string(n) + " frames of " + std::to_string(options.width) + "x" +
                                   std::to_string(options.height) + " exceed the limit of " +
                                   std::to_string(kMaxGifPixels) + " pixels per animation");
  std::vector<GifFrame> frames;
  const double t0 = scene.samples.front().t;
  for (std::size_t k = 0; k < n; ++k) {
    const double a = 100.0 * duration * k / n, b = 100.0 * duration * (k + 1) / n;
    const int delay = std::max(2, static_cast<int>(std::lround(b) - std::lround(a)));
    frames.push_back({nearest_sample(scene, t0 + duration * k / n), delay});
  }
  return frames;
}

std::vector<std::uint8_t> render_gif(const GaitScene& scene, const RenderOptions& options) {
  const std::vector<GifFrame> frames = gif_frames(scene, options);
  ThreadResources& r = resources();
  GifWriter writer(options.width, options.height);
  for (const GifFrame& f : frames)
    writer.add_frame(draw(draw_figure(scene, f.sample, options, r.get_font()), options), f.delay_cs);
  return writer.finish();
}

std::vector<std::uint8_t> render_gif(const nlohmann::json& trajectory, const RenderOptions& options) {
  validate(options);
  return render_gif(gait_scene_from_json(trajectory), options);
}

// --- plots -------------------------------------------------------------------------------------------

const std::vector<std::string>& plot_names() {
  static const std::vector<std::string> names{"torque-velocity", "normal-forces", "joints", "alpha", "torque-time",
                                              "criterion-speed"};
  return names;
}

bool plot_takes_sweep(std::string_view name) {
  const auto& names = plot_names();
  if (std::find(names.begin(), names.end(), name) == names.end()) {
    std::string list;
    for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
    throw FieldError("plot", "unknown plot \"" + std::string(name) + "\" (expected one of " + list + ")");
  }
  return name == "criterion-speed";
}

const GaitLimits* limits_of(const GaitScene& scene, const RenderOptions& options) {
  if (options.limits) return &*options.limits;
  return scene.limits ? &*scene.limits : nullptr;
}

const GaitLimits& drawn_limits(const GaitScene& scene, const RenderOptions& options, std::string_view what) {
  if (const GaitLimits* l = limits_of(scene, options)) return *l;
  throw FieldError("limits", "the " + std::string(what) +
                                 " plot draws the limits, and the trajectory document carries none (give a limits document)");
}

namespace {

Chart make_chart(std::string_view name, const nlohmann::json& document, const RenderOptions& options) {
  if (plot_takes_sweep(name)) return criterion_speed_chart(sweeps_from_json(document));
  const GaitScene scene = gait_scene_from_json(document);
  if (name == "torque-velocity") return torque_velocity_chart(scene, drawn_limits(scene, options, name));
  if (name == "normal-forces") return normal_forces_chart(scene, drawn_limits(scene, options, name));
  if (name == "joints") return joints_chart(scene);
  if (name == "torque-time") return torque_time_chart(scene, drawn_limits(scene, options, name));
  return alpha_chart(scene);
}

}  // namespace

PlotAxes plot_axes(std::string_view name, const nlohmann::json& document, const RenderOptions& options) {
  validate(options);
  const Chart chart = make_chart(name, document, options);
  return layout_chart(chart, resources().get_font(), options.width, options.height);
}

Image render_plot(std::string_view name, const nlohmann::json& document, const RenderOptions& options) {
  validate(options);
  const Chart chart = make_chart(name, document, options);
  Font& font = resources().get_font();
  const PlotAxes axes = layout_chart(chart, font, options.width, options.height);
  return draw(draw_chart(chart, axes, font, options.width, options.height), options);
}

std::vector<std::uint8_t> render_plot_png(std::string_view name, const nlohmann::json& document,
                                          const RenderOptions& options) {
  return encode_png(render_plot(name, document, options));
}

}  // namespace gaitsynth::render
