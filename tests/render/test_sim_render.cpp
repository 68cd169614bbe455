// The simulated walk as a GIF with the plan ghosted (render/sim_render.hpp), from documents only: a
// synthetic trajectory stands in for the simulation's samples.
#include <gif_lib.h>
#include <gtest/gtest.h>

#include <cstring>

#include "render/sim_render.hpp"
#include "render/scene.hpp"
#include "tests/render/synthetic_trajectory.hpp"

namespace gaitsynth::render {
namespace {

struct Bytes {
  const std::vector<std::uint8_t>* data;
  std::size_t at = 0;
};

int read_bytes(GifFileType* gif, GifByteType* out, int n) {
  auto* r = static_cast<Bytes*>(gif->UserData);
  const int k = static_cast<int>(std::min<std::size_t>(n, r->data->size() - r->at));
  std::memcpy(out, r->data->data() + r->at, k);
  r->at += k;
  return k;
}

// Frame count and the raster of the first frame (palette indices).
std::pair<int, std::vector<GifByteType>> first_frame(const std::vector<std::uint8_t>& bytes) {
  Bytes reader{&bytes};
  int error = 0;
  GifFileType* gif = DGifOpen(&reader, read_bytes, &error);
  EXPECT_TRUE(gif);
  if (!gif) return {0, {}};
  EXPECT_EQ(DGifSlurp(gif), GIF_OK);
  const SavedImage& s = gif->SavedImages[0];
  std::vector<GifByteType> raster(s.RasterBits, s.RasterBits + s.ImageDesc.Width * s.ImageDesc.Height);
  const int n = gif->ImageCount;
  DGifCloseFile(gif, &error);
  return {n, raster};
}

nlohmann::json simulation_of(const nlohmann::json& trajectory) {
  return {{"schema", "gaitsynth.simulation/1"},
          {"speed", {{"measured", trajectory["speed"]}, {"planned", trajectory["speed"]}}},
          {"step_length", {{"measured", trajectory["step_length"]}, {"planned", trajectory["step_length"]}}},
          {"half_steps_completed", trajectory["half_steps"]},
          {"samples", trajectory["samples"]}};
}

TEST(SimulationGif, DrawsTheWalkWithThePlanGhosted) {
  const nlohmann::json walk = testing::synthetic_trajectory();
  nlohmann::json shifted = walk;  // the plan 0.15 m ahead of the walk
  for (auto& s : shifted["samples"])
    for (const char* point : {"hip", "torso_top", "com"}) s[point][0] = s[point][0].get<double>() + 0.15;
  for (auto& s : shifted["samples"])
    for (const char* group : {"knees", "feet"})
      for (const char* leg : {"a", "b"}) s[group][leg][0] = s[group][leg][0].get<double>() + 0.15;
  RenderOptions options;
  options.width = 160;
  options.height = 120;
  const auto alone = first_frame(render_gif(walk, options));
  const auto ghosted = first_frame(render_simulation_gif(simulation_of(walk), shifted, options));
  // one frame per instant of the walk, as the plain animation of the same samples
  EXPECT_EQ(ghosted.first, alone.first);
  EXPECT_GT(ghosted.first, 10);
  // the ghost changes pixels away from the walked figure
  ASSERT_EQ(alone.second.size(), ghosted.second.size());
  std::size_t changed = 0;
  for (std::size_t i = 0; i < alone.second.size(); ++i) changed += alone.second[i] != ghosted.second[i];
  EXPECT_GT(changed, 100u);
}

TEST(SimulationGif, BadDocumentsNameTheField) {
  const nlohmann::json walk = testing::synthetic_trajectory();
  try {
    render_simulation_gif(walk, walk);  // a trajectory is not a simulation
    FAIL();
  } catch (const FieldError& e) {
    EXPECT_NE(std::string(e.what()).find("schema"), std::string::npos);
  }
  nlohmann::json sim = simulation_of(walk);
  sim.erase("samples");
  EXPECT_THROW(render_simulation_gif(sim, walk), FieldError);
}

}  // namespace
}  // namespace gaitsynth::render

#include "render/style.hpp"
#include "tests/render/render_test_support.hpp"

namespace gaitsynth::render {
namespace {

TEST(SimulationPlots, TrackingAndLimitCycleDrawBothCurves) {
  nlohmann::json walk = testing::synthetic_trajectory();
  // the simulation's own fields: α and α̇ of each sample (from q and the stance tibia)
  for (auto& s : walk["samples"]) {
    s["alpha"] = s["q"][0];
    s["alpha_dot"] = -0.5;
  }
  RenderOptions options;
  options.width = 400;
  options.height = 300;
  for (const std::string& name : simulation_plot_names()) {
    const Image image = testing::decode_png(render_simulation_plot_png(name, simulation_of(walk), walk, options));
    EXPECT_EQ(image.width, 400) << name;
    EXPECT_EQ(image.height, 300) << name;
    // the simulated series' colour is drawn
    const Rgba colour = name == "tracking" ? style::kSeries[0] : style::kLegA;
    EXPECT_GT(testing::count_pixels(image, [&](std::array<std::uint8_t, 4> p) { return testing::distance(p, colour) < 30; }), 50u) << name;
  }
  EXPECT_THROW(render_simulation_plot_png("nope", simulation_of(walk), walk, options), FieldError);
}

}  // namespace
}  // namespace gaitsynth::render
