// Design studies (docs/studies.md): a base request, axes that vary one numeric field of the
// robot or limits documents each, and speeds; every combination (a cell) is one optimization.
// This file reads and checks the study document, makes the grid, applies a field path to the
// documents, and writes the cells table (CSV). The server and the command line share it.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/optimizer.hpp"

namespace gaitsynth::io {

using json = nlohmann::json;

inline constexpr const char* kStudySchema = "gaitsynth.study/1";

// Every problem found in a study document, each naming its field ("axes[1].steps").
struct FieldProblem {
  std::string field;
  std::string message;
};

class StudySpecError : public std::runtime_error {
 public:
  explicit StudySpecError(std::vector<FieldProblem> problems);
  const std::vector<FieldProblem>& problems() const { return problems_; }

 private:
  std::vector<FieldProblem> problems_;
};

struct StudyAxis {
  std::string field;           // "robot.links.torso.mass", "limits.torque_template[0][1]"
  std::vector<double> values;  // in the order given (a range: from → to)
};

struct StudySpec {
  json base = json::object();  // robot?, limits?, coulomb_friction?, solver? as given
  json robot;                  // the whole robot document of the base (defaults filled in)
  json limits;                 // the whole limits document of the base
  std::vector<StudyAxis> axes;
  std::vector<double> speeds;
  json document;               // the study as submitted

  // cells = Π |axis values| × |speeds|
  long cell_count() const;
  // [n_axis0, n_axis1, ..., n_speeds]
  std::vector<int> shape() const;
};

// One combination. Its index runs over the grid with the speed fastest, then the last axis.
struct StudyCell {
  int index = 0;
  std::vector<int> grid;       // the index along each axis, then the speed's
  std::vector<double> values;  // the axis values
  double speed = 0;
  json robot, limits;          // the base documents with the axis values applied
};

// What a study accepts; the server sets these from its configuration.
struct StudyLimits {
  long max_cells = 10000;
  int max_axes = 4;
  int max_values = 1000;  // per axis, and speeds
  double min_speed = 0.01, max_speed = 3.0;
};

// Reads and checks a study document: {"base"?: {...}, "axes": [...], "speeds": [...]}; each axis
// {"field", "values": [...]} or {"field", "from", "to", "steps"}; speeds a list or {from, to,
// steps}. Every axis value is applied to the base documents and checked by their own parsers.
// Throws StudySpecError naming every bad field. Base robot and limits are parsed with
// robot_from_json/limits_from_json over RABBIT and the default limits.
StudySpec study_spec_from_json(const json& doc, const StudyLimits& limits = {});

// The grid {from, to, steps}: from + i (to − from)/(steps − 1), made by index and rounded to 12
// significant digits (0.15 prints as 0.15); steps 1 gives {from}.
std::vector<double> value_grid(double from, double to, int steps);

// Every cell of the study, in index order.
std::vector<StudyCell> study_cells(const StudySpec& spec);
// One cell by its index (0 ≤ index < cell_count()).
StudyCell study_cell(const StudySpec& spec, int index);

// Sets the number at `path` ("robot.links.femur.length", "limits.torque_template[1][0]") in
// documents {"robot": {...}, "limits": {...}}. Throws DocumentError naming `where` when the path
// does not exist or does not hold a number.
void apply_field_path(json& documents, const std::string& path, double value, const std::string& where);

// The optimization request of a cell (its robot and limits documents parsed over the defaults).
OptimizeRequest cell_request(const StudySpec& spec, const StudyCell& cell);

// The cells nearest to the one at `grid` (axis indices, then the speed index) in a grid of
// `shape`, in the order a warm start prefers them: the same robot variant at the speeds 1 step
// away, then each axis 1 step away at the same speed; then 2 steps, then 3. Cell indices.
std::vector<int> neighbour_cells(const std::vector<int>& grid, const std::vector<int>& shape);

// One cell's optimization, as the server's workers and `gaitsynth study` run it: from `warm` (a
// finished neighbour's gait) when given, and again from the default start when that ends
// infeasible, keeping the better (as a sweep does, engine/sweep.cpp). The same inputs give the
// same result wherever it runs, so a stored cell can be replayed (`gaitsynth optimize --replay`).
OptimizeResult optimize_cell(OptimizeRequest request, const std::optional<Parameters>& warm,
                             const ProgressCallback& progress = {}, const CancelToken* cancel = nullptr);

// One row of the cells table.
struct StudyCellRow {
  int index = 0;
  std::vector<double> values;
  double speed = 0;
  std::string status;       // queued, running, succeeded, failed, cancelled
  bool has_result = false;  // the rest holds only with a result
  bool feasible = false;
  double criterion = 0, step_length = 0, ss_duration = 0, ds_duration = 0, elapsed_s = 0;
  std::string limiting_constraint;
};

inline constexpr const char* kStudyCsvComment =
    "# gaitsynth.study_cells/1 csv; SI units: speed m/s; criterion N^2 m s; step_length m; durations s; "
    "elapsed_s s (solver wall time); axis columns in the unit of their field (docs/studies.md §3)";
// The comment line, the header (index, each axis field, speed, status, feasible, criterion,
// step_length, single_support_duration, double_support_duration, limiting_constraint, elapsed_s),
// one row per cell; empty fields where a cell has no result.
std::string study_cells_csv(const std::vector<std::string>& fields, const std::vector<StudyCellRow>& rows);

}  // namespace gaitsynth::io
