// `gaitsynth render` (docs/api.md §3): a stick-figure frame (PNG), the animation (GIF) or one of the
// paper's plots (PNG), from a trajectory document, or for `--plot criterion-speed` from one or two
// sweep documents.
#include <cstdint>
#include <fstream>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "app/commands.hpp"
#include "app/json_file.hpp"
#include "render/render.hpp"

namespace gaitsynth::app {

namespace {

using nlohmann::json;

void write_bytes(const std::string& path, const std::string& option, const std::vector<std::uint8_t>& bytes) {
  std::ofstream out(path, std::ios::binary);
  if (out) out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  if (!out) throw CLI::ValidationError(option, "cannot write " + path);
}

struct RenderArgs {
  std::string trajectory, gif, png, plot, limits, backend = "osmesa";
  std::vector<std::string> sweeps;
  long long frame = 0;
  int width = 640, height = 480;
  double frame_interval = 0.04;
};

// The command-line option a render error is about.
std::string option_of(const render::FieldError& e, const RenderArgs& a) {
  const std::string& f = e.field();
  if (f == "width" || f == "height") return "--" + f;
  if (f == "frame") return "--frame";
  if (f == "frames" || f == "frame_interval") return "--frame-interval";
  if (f == "plot") return "--plot";
  if (f.rfind("limits", 0) == 0 && !a.limits.empty()) return "--limits";
  if (a.plot == "criterion-speed") return "--sweep";
  return "--trajectory";
}

int run(const RenderArgs& a) {
  render::RenderOptions options;
  options.width = a.width;
  options.height = a.height;
  options.frame_interval = a.frame_interval;
  options.backend = render::parse_backend(a.backend);
  try {
    if (!a.limits.empty()) {
      // a partial limits document changes only the fields it gives, on top of the trajectory's own
      render::GaitLimits base;
      if (!a.trajectory.empty())
        if (const json t = read_json_file(a.trajectory, "--trajectory"); t.is_object() && t.contains("limits"))
          base = render::gait_limits_from_json(t["limits"]);
      options.limits = render::gait_limits_from_json(read_json_file(a.limits, "--limits"), base);
    }
    render::validate(options);
    std::vector<std::uint8_t> bytes;
    std::string out, out_option;
    if (!a.gif.empty()) {
      bytes = render::render_gif(read_json_file(a.trajectory, "--trajectory"), options);
      out = a.gif, out_option = "--gif";
    } else if (!a.plot.empty()) {
      json document;
      if (render::plot_takes_sweep(a.plot)) {
        if (a.sweeps.size() == 1) {
          document = read_json_file(a.sweeps[0], "--sweep");
        } else {
          document = json::array();
          for (const std::string& path : a.sweeps) document.push_back(read_json_file(path, "--sweep"));
        }
      } else {
        document = read_json_file(a.trajectory, "--trajectory");
      }
      bytes = render::render_plot_png(a.plot, document, options);
      out = a.png, out_option = "--png";
    } else {
      bytes = render::render_frame_png(read_json_file(a.trajectory, "--trajectory"), static_cast<std::size_t>(a.frame),
                                       options);
      out = a.png, out_option = "--png";
    }
    write_bytes(out, out_option, bytes);
    std::cout << "wrote " << out << " (" << bytes.size() << " bytes, " << a.width << "x" << a.height << ")\n";
    return kExitOk;
  } catch (const render::FieldError& e) {
    throw CLI::ValidationError(option_of(e, a), e.what());
  }
}

}  // namespace

void register_render_command(CLI::App& app, Action& action) {
  auto a = std::make_shared<RenderArgs>();
  CLI::App* cmd = app.add_subcommand(
      "render", "draw a trajectory: a stick-figure frame (PNG), the animation (GIF) or one of the paper's plots (PNG)");
  cmd->add_option("--trajectory", a->trajectory, "gaitsynth.trajectory/1 document");
  CLI::Option* gif = cmd->add_option("--gif", a->gif, "write the looping animation here");
  CLI::Option* frame = cmd->add_option("--frame", a->frame, "draw sample K of the trajectory (0-based) into --png")
                           ->check(CLI::Range(0LL, 10000000LL));
  CLI::Option* plot =
      cmd->add_option("--plot", a->plot, "draw this plot into --png")->check(CLI::IsMember(render::plot_names()));
  CLI::Option* png = cmd->add_option("--png", a->png, "the PNG to write (with --frame or --plot)");
  CLI::Option* sweep = cmd->add_option("--sweep", a->sweeps,
                                       "for --plot criterion-speed: one or two gaitsynth.sweep/1 documents "
                                       "(with and without Coulomb friction)")
                           ->expected(1, 2);
  cmd->add_option("--width", a->width, "image width, px")
      ->check(CLI::Range(render::kMinImageSize, render::kMaxImageSize));
  cmd->add_option("--height", a->height, "image height, px")
      ->check(CLI::Range(render::kMinImageSize, render::kMaxImageSize));
  cmd->add_option("--frame-interval", a->frame_interval, "time between GIF frames, s")->check(CLI::Range(0.02, 1.0));
  cmd->add_option("--limits", a->limits,
                  "gaitsynth.limits/1 (or result) document: motor template, minimum normal force, clearance");
  cmd->add_option("--backend", a->backend, "GL backend")->check(CLI::IsMember({"osmesa", "egl"}));

  cmd->callback([a, &action, gif, frame, plot, png, sweep] {
    // exactly one output, with the files it needs
    const int outputs = (gif->count() > 0) + (frame->count() > 0) + (plot->count() > 0);
    if (outputs != 1)
      throw CLI::ValidationError("--gif/--frame/--plot", "give exactly one of --gif, --frame K or --plot NAME");
    if (gif->count() && png->count()) throw CLI::ValidationError("--png", "not used with --gif");
    if (!gif->count() && !png->count()) throw CLI::ValidationError("--png", "required with --frame and --plot");
    const bool by_sweep = a->plot == "criterion-speed";
    if (by_sweep) {
      if (!sweep->count()) throw CLI::ValidationError("--sweep", "required by --plot criterion-speed");
      if (!a->trajectory.empty())
        throw CLI::ValidationError("--trajectory", "not used by --plot criterion-speed (give --sweep)");
    } else {
      if (sweep->count()) throw CLI::ValidationError("--sweep", "only used by --plot criterion-speed");
      if (a->trajectory.empty()) throw CLI::ValidationError("--trajectory", "required");
    }
    action = [a] { return run(*a); };
  });
}

}  // namespace gaitsynth::app
