// Drawings of a closed-loop simulation (`gaitsynth.simulation/1`, docs/simulation.md): the simulated
// walk as a GIF with the planned stick figure ghosted over it. Documents only, like the rest of
// the layer.
#pragma once

#include <cstdint>
#include <vector>

#include <nlohmann/json.hpp>

#include "render/draw_list.hpp"
#include "render/render.hpp"
#include "render/text.hpp"

namespace gaitsynth::render {

// The simulated walk (every sample of the simulation document) at real time; each frame also shows
// the planned figure of `planned_trajectory` (a `gaitsynth.trajectory/1` of the same gait, as many
// half steps as were walked) at the same instant, drawn translucent grey. Throws FieldError naming the
// field of a document that does not validate.
std::vector<std::uint8_t> render_simulation_gif(const nlohmann::json& simulation,
                                                const nlohmann::json& planned_trajectory,
                                                const RenderOptions& options = {});

// The simulation's samples as a trajectory document (the fields a stick figure needs).
nlohmann::json simulation_as_trajectory(const nlohmann::json& simulation);

// Shared with render.cpp: drawing a list with the calling thread's renderer, its font, and the
// sample of a scene nearest an instant.
Image draw_image(const DrawList& list, const RenderOptions& options);
Font& thread_font();
std::size_t nearest_sample_at(const GaitScene& scene, double t);

}  // namespace gaitsynth::render

namespace gaitsynth::render {

// Plots of a simulation against its plan:
// - "tracking": the four joint angles and α against time, simulated (solid) and planned at the
//   same instant (dashed);
// - "limit-cycle": α̇ against α, simulated half step after half step and planned (the limit cycle
//   a walk converging to the gait approaches).
const std::vector<std::string>& simulation_plot_names();
std::vector<std::uint8_t> render_simulation_plot_png(const std::string& name, const nlohmann::json& simulation,
                                                     const nlohmann::json& planned_trajectory,
                                                     const RenderOptions& options = {});

}  // namespace gaitsynth::render
