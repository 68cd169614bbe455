// Render benchmarks: a 640x480 frame as PNG, the GIF of two half steps at 480x360, and each plot
// at 640x480, all from the trajectory document as the server receives it. The document is built
// once and every benchmark renders once before timing, so the thread's GL context, shader and
// glyph atlas exist (their creation is not what is measured).
#ifdef GAITSYNTH_HAS_RENDER

#include <benchmark/benchmark.h>

#include "render/render.hpp"
#include "tests/render/synthetic_trajectory.hpp"

namespace {

using namespace gaitsynth::render;

const nlohmann::json& trajectory() {
  static const nlohmann::json doc = testing::synthetic_trajectory();  // two half steps, 1.2 s, 242 samples
  return doc;
}

const nlohmann::json& sweeps() {
  static const nlohmann::json doc =
      nlohmann::json::array({testing::synthetic_sweep(true), testing::synthetic_sweep(false)});
  return doc;
}

void BM_RenderFrame(benchmark::State& state) {
  const RenderOptions options;  // 640x480
  benchmark::DoNotOptimize(render_frame_png(trajectory(), 60, options));
  std::size_t bytes = 0;
  for (auto _ : state) {
    const auto png = render_frame_png(trajectory(), 60, options);
    bytes = png.size();
    benchmark::DoNotOptimize(png.data());
  }
  state.counters["png_bytes"] = static_cast<double>(bytes);
}
BENCHMARK(BM_RenderFrame)->Unit(benchmark::kMillisecond);

void BM_RenderGif(benchmark::State& state) {
  RenderOptions options;
  options.width = 480;
  options.height = 360;
  benchmark::DoNotOptimize(render_gif(trajectory(), options));
  std::size_t bytes = 0;
  for (auto _ : state) {
    const auto gif = render_gif(trajectory(), options);
    bytes = gif.size();
    benchmark::DoNotOptimize(gif.data());
  }
  state.counters["gif_bytes"] = static_cast<double>(bytes);
  state.counters["frames"] = 30;
}
BENCHMARK(BM_RenderGif)->Unit(benchmark::kMillisecond);

void BM_RenderPlot(benchmark::State& state) {
  const std::string& name = plot_names().at(static_cast<std::size_t>(state.range(0)));
  const nlohmann::json& doc = plot_takes_sweep(name) ? sweeps() : trajectory();
  const RenderOptions options;
  benchmark::DoNotOptimize(render_plot_png(name, doc, options));
  for (auto _ : state) {
    const auto png = render_plot_png(name, doc, options);
    benchmark::DoNotOptimize(png.data());
  }
  state.SetLabel(name);
}
BENCHMARK(BM_RenderPlot)->DenseRange(0, 4)->Unit(benchmark::kMillisecond);

}  // namespace

#endif  // GAITSYNTH_HAS_RENDER
