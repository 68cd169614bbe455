// Plots of a design study (docs/studies.md), drawn from its cells document only:
//   heatmap  — C_Γ over two axes at one speed; infeasible cells filled in the colour of their
//              limiting constraint and crossed, cells without a result grey;
//   curves   — C_Γ against speed, one curve per value of one axis (the other axes at their first
//              value);
//   frontier — the highest feasible speed against one axis (the other axes at their first value).
// The document: {"axes": [{"field", "values"}], "speeds": [...], "cells": [{"index", "values":
// {field: v}, "speed", "status", "feasible"?, "criterion"?, "limiting_constraint"?}]}, as the
// server's GET /v1/studies/{id}/cells lists them.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "render/chart.hpp"
#include "render/render.hpp"

namespace gaitsynth::render {

struct StudyPlotQuery {
  std::string x, y;             // heatmap axes (fields); default the first and second axis
  std::string axis;             // curves and frontier: the axis (field); default the first
  std::optional<double> speed;  // heatmap: the speed; default the first
};

const std::vector<std::string>& study_plot_names();  // heatmap, curves, frontier

// The chart of a study plot. Throws FieldError naming the query field ("x", "speed", ...) or the
// document's field that is wrong.
Chart study_chart(const std::string& name, const nlohmann::json& cells, const StudyPlotQuery& query);
Image render_study_plot(const std::string& name, const nlohmann::json& cells, const StudyPlotQuery& query,
                        const RenderOptions& options);
std::vector<std::uint8_t> render_study_plot_png(const std::string& name, const nlohmann::json& cells,
                                                const StudyPlotQuery& query, const RenderOptions& options = {});
// Where the plot's axes land (for tests and for clicking a cell).
PlotAxes study_plot_axes(const std::string& name, const nlohmann::json& cells, const StudyPlotQuery& query,
                         const RenderOptions& options);

// The heatmap's colours: C_Γ at t ∈ [0, 1] of its range (dark blue → green → yellow), and the
// k-th limiting constraint in the order of their names.
Rgba criterion_colour(double t);
Rgba constraint_colour(std::size_t k);
inline constexpr Rgba kNoResultColour{200, 200, 200};

}  // namespace gaitsynth::render
