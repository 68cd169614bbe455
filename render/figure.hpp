// The stick figure of one trajectory sample, as a draw list.
#pragma once

#include <cstddef>

#include "render/draw_list.hpp"
#include "render/render.hpp"
#include "render/text.hpp"

namespace gaitsynth::render {

// Torso, femurs and tibias as thick anti-aliased segments (leg a and leg b in their colours),
// joints as discs; with decorations also the ground line with ticks every 0.1 m, a marker under
// each foot on the ground, the centre of mass, the swing-clearance parabola y_max·(1 − x²/d²)
// around the stance foot during single support, and time, phase and speed written on the frame.
DrawList draw_figure(const GaitScene& scene, std::size_t frame, const RenderOptions& options, Font& font);

}  // namespace gaitsynth::render
