// The off-screen render layer: stick-figure frames (PNG), the animation (GIF) and the paper's
// plots (PNG), drawn with OpenGL on the CPU (OSMesa, or EGL surfaceless with Mesa's llvmpipe).
//
// Every function here is safe to call from several threads at once: each thread owns its own GL
// context per backend (created on first use, kept for the thread's lifetime), its own FreeType
// library and its own glyph atlas. Inputs are the JSON documents (docs/api.md §1), read into a scene
// description (scene.hpp) before anything is drawn: the renderer never sees engine internals.
//
// Errors: a document or an option that fails validation throws render::FieldError (a
// std::invalid_argument) whose message starts with the offending field; a GL backend that cannot
// be created throws std::runtime_error.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "render/scene.hpp"

namespace gaitsynth::render {

// How the GL context is made. The drawing code is the same for both.
enum class Backend {
  osmesa,  // libOSMesa (Mesa's off-screen library, gallium llvmpipe); the default
  egl,     // EGL_MESA_platform_surfaceless with a configless, surfaceless desktop GL 3.3 context
};

std::string_view backend_name(Backend backend);
// Parses "osmesa" or "egl"; throws FieldError("backend", ...) otherwise.
Backend parse_backend(std::string_view name);
// Whether a context of this backend can be created on this machine. When it cannot, `reason`
// (if given) receives the explanation. Creates (and keeps) the calling thread's context.
bool backend_available(Backend backend, std::string* reason = nullptr);
// GL_RENDERER / GL_VERSION of the calling thread's context, e.g. "llvmpipe (LLVM 15.0.6, 256 bits)".
std::string backend_description(Backend backend);

// Reads torque_template, max_joint_rate, min_normal_force and swing_clearance from a
// `gaitsynth.limits/1` document (or the "limits" of a `gaitsynth.result/1` or
// `gaitsynth.trajectory/1`); absent fields keep `base`, other fields are ignored (they are the
// engine's). The result must be complete. Throws FieldError("limits.<field>", ...).
GaitLimits gait_limits_from_json(const nlohmann::json& document, const GaitLimits& base = {});
// Throws FieldError("limits.<field>", ...) unless every field is present and admissible.
void validate(const GaitLimits& limits);

// Size limits, checked by validate(). Units: pixels, seconds, frames.
constexpr int kMinImageSize = 32;
constexpr int kMaxImageSize = 4096;
constexpr long long kMaxImagePixels = 3840LL * 2160LL;  // per image (frame or plot)
constexpr std::size_t kMaxGifFrames = 1500;
constexpr long long kMaxGifPixels = 250'000'000LL;  // width·height·frames of one GIF

struct RenderOptions {
  int width = 640;   // px, [kMinImageSize, kMaxImageSize]
  int height = 480;  // px, [kMinImageSize, kMaxImageSize]; width·height ≤ kMaxImagePixels
  Backend backend = Backend::osmesa;
  double frame_interval = 0.04;  // s between GIF frames, [0.02, 1] (GIF delays are in 1/100 s, ≥ 2)
  bool decorations = true;       // frames: ground, ticks, text, CoM, contacts, clearance; false = figure only
  std::optional<GaitLimits> limits;  // instead of the limits the trajectory document carries
};

// The limits drawn for a scene: the options' override, else the document's; nullptr when neither.
const GaitLimits* limits_of(const GaitScene& scene, const RenderOptions& options);
// The same, for a drawing that cannot do without them: throws FieldError("limits", ...) naming `what`.
const GaitLimits& drawn_limits(const GaitScene& scene, const RenderOptions& options, std::string_view what);

// One numeric option, documented once: validation messages (and the server's docs) come from here.
struct OptionField {
  std::string_view name;
  std::string_view unit;
  double min, max;
  std::string_view description;
};
const std::vector<OptionField>& option_fields();  // width, height, frame_interval

// Throws FieldError naming the field and its allowed range, e.g.
// "width: 10 is out of range [32, 4096] px".
void validate(const RenderOptions& options);

// An RGBA image, 8 bits per channel, rows top to bottom.
struct Image {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgba;
  std::array<std::uint8_t, 4> at(int x, int y) const {
    const std::size_t i = 4 * (static_cast<std::size_t>(y) * width + x);
    return {rgba[i], rgba[i + 1], rgba[i + 2], rgba[i + 3]};
  }
};

// --- stick figure -----------------------------------------------------------------------------
// Frame k is sample k of the trajectory document (0 ≤ k < frame_count); out of range throws
// FieldError("frame", ...).
std::size_t frame_count(const nlohmann::json& trajectory);
Image render_frame(const GaitScene& scene, std::size_t frame, const RenderOptions& options);
std::vector<std::uint8_t> render_frame_png(const nlohmann::json& trajectory, std::size_t frame,
                                           const RenderOptions& options = {});
std::vector<std::uint8_t> render_frame_png(const GaitScene& scene, std::size_t frame,
                                           const RenderOptions& options = {});

// --- animation --------------------------------------------------------------------------------
// The whole trajectory as a looping GIF played at real time: frames every ≈ frame_interval,
// each showing the sample nearest its instant; delays in 1/100 s summing to the duration.
struct GifFrame {
  std::size_t sample;  // index into GaitScene::samples
  int delay_cs;        // display time, 1/100 s (≥ 2)
};
std::vector<GifFrame> gif_frames(const GaitScene& scene, const RenderOptions& options);
std::vector<std::uint8_t> render_gif(const nlohmann::json& trajectory, const RenderOptions& options = {});
std::vector<std::uint8_t> render_gif(const GaitScene& scene, const RenderOptions& options = {});

// --- plots (the paper's figures 4-8) ---------------------------------------------------------
// "torque-velocity", "normal-forces", "joints", "alpha", "torque-time" take a trajectory document;
// "criterion-speed" takes a sweep document or a JSON array of one or two of them (with and
// without Coulomb friction).
const std::vector<std::string>& plot_names();
bool plot_takes_sweep(std::string_view name);  // throws FieldError("plot", ...) for an unknown name
Image render_plot(std::string_view name, const nlohmann::json& document, const RenderOptions& options);
std::vector<std::uint8_t> render_plot_png(std::string_view name, const nlohmann::json& document,
                                          const RenderOptions& options = {});

// Where a plot's axes land: the data → pixel map of the drawn plot (pixel coordinates are
// continuous, x right and y down from the image's top-left corner; pixel (i, j) covers
// [i, i+1) × [j, j+1)).
struct PlotAxes {
  double x_min = 0, x_max = 1, y_min = 0, y_max = 1;  // data range of the axes box
  double left = 0, right = 1, top = 0, bottom = 1;    // the box's edges, px
  std::vector<double> x_ticks, y_ticks;               // data values of the labelled ticks
  Vec2 to_pixel(Vec2 data) const {
    return {left + (data.x - x_min) / (x_max - x_min) * (right - left),
            bottom - (data.y - y_min) / (y_max - y_min) * (bottom - top)};
  }
};
PlotAxes plot_axes(std::string_view name, const nlohmann::json& document, const RenderOptions& options);

// --- encoding ---------------------------------------------------------------------------------
std::vector<std::uint8_t> encode_png(const Image& image);

}  // namespace gaitsynth::render
