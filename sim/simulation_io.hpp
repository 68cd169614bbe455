// `gaitsynth.simulation/1`: the report of a closed-loop simulation (docs/simulation.md), and the
// request fields of a simulation (the same names on the CLI's JSON and the HTTP body).
#pragma once

#include "engine/io/documents.hpp"
#include "sim/simulate.hpp"

namespace gaitsynth::sim {

inline constexpr const char* kSimulationSchema = "gaitsynth.simulation/1";

io::json report_to_json(const SimulationReport& report, const SimulationSettings& settings, bool with_samples = true);
io::json settings_to_json(const SimulationSettings& settings);
// Fields present override `base`; unknown fields, NaN or out-of-range values throw io::DocumentError
// naming the field (prefixed by `where`).
SimulationSettings settings_from_json(const io::json& doc, const SimulationSettings& base, const std::string& where = "");

// The simulated walk as a `gaitsynth.trajectory/1`-shaped document (the fields render draws).
io::json simulated_trajectory_json(const io::json& simulation_document);

}  // namespace gaitsynth::sim
