// The JSON documents (docs/api.md §1): robot, limits, parameters, evaluation/result, trajectory (JSON
// and CSV). Shared by the command line and the server. Each field of the robot and the limits is
// described once, in a table (documents.cpp), from which parsing, validation messages, defaults and
// the documentation (`field_table_markdown`) all derive.
#pragma once

#include <stdexcept>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "engine/gait.hpp"
#include "engine/optimizer.hpp"
#include "engine/robot.hpp"
#include "engine/trajectory.hpp"

namespace gaitsynth::io {

using json = nlohmann::json;

// A document that fails validation. `path` names the field (JSON-pointer-like, dots), `what()`
// says what is wrong with it.
class DocumentError : public std::runtime_error {
 public:
  DocumentError(std::string path, const std::string& message)
      : std::runtime_error(path.empty() ? message : path + ": " + message),
        text_(path.empty() ? message : path + ": " + message), path_(std::move(path)) {}
  const std::string& path() const { return path_; }
  // what(), whole: a path may hold a NUL (a JSON key "speed\u0000"), where what() would end.
  const std::string& text() const { return text_; }

 private:
  std::string text_;
  std::string path_;
};

inline constexpr const char* kRobotSchema = "gaitsynth.robot/1";
inline constexpr const char* kLimitsSchema = "gaitsynth.limits/1";
inline constexpr const char* kParametersSchema = "gaitsynth.parameters/1";
inline constexpr const char* kEvaluationSchema = "gaitsynth.evaluation/1";
inline constexpr const char* kResultSchema = "gaitsynth.result/1";
inline constexpr const char* kTrajectorySchema = "gaitsynth.trajectory/1";
inline constexpr const char* kSweepSchema = "gaitsynth.sweep/1";

json robot_to_json(const Robot& robot);
// Fields present override `base` (so a request may change one mass); unknown fields are rejected.
// `where` prefixes error paths (e.g. "robot").
Robot robot_from_json(const json& doc, const Robot& base, const std::string& where = "robot");

json limits_to_json(const Limits& limits);
Limits limits_from_json(const json& doc, const Limits& base, const std::string& where = "limits");

// The names of the solver's enums in documents ("optimal", "slsqp", …); parse_* return nullopt for
// an unknown name.
const char* status_name(OptimizeStatus status);
std::optional<OptimizeStatus> parse_status(const std::string& name);
const char* algorithm_name(Algorithm algorithm);
std::optional<Algorithm> parse_algorithm(const std::string& name);

json parameters_to_json(const Parameters& p);
Parameters parameters_from_json(const json& doc, const std::string& where = "parameters");

using gaitsynth::kConstraintTolerance;

// [{"name", "level", "value", "satisfied"}...] per constraint group (value = max over its rows).
json constraints_to_json(const GaitEvaluator& evaluator, const Evaluation& evaluation);

// `gaitsynth evaluate` output: criterion, durations, defined, feasible, constraints.
json evaluation_to_json(const GaitEvaluator& evaluator, const Parameters& p, const Evaluation& evaluation);

json trajectory_to_json(const Trajectory& trajectory, const Robot& robot);
// Its parts, for writing it a piece at a time (trajectory_text.hpp): every field but the samples
// (with "samples": []), and one sample.
json trajectory_header_to_json(const Trajectory& trajectory, const Robot& robot);
json trajectory_sample_to_json(const TrajectorySample& sample);
// The first line of the CSV: schema version and units (docs/api.md, "Trajectory CSV").
inline constexpr const char* kTrajectoryCsvComment =
    "# gaitsynth.trajectory/1 csv; SI units: t s; positions m; velocities m/s; accelerations m/s^2; "
    "angles rad; angular velocities and joint rates rad/s; angular accelerations rad/s^2; torques N m; "
    "reactions N; columns: docs/api.md (Trajectory CSV)";
// The comment line, the column header, then one row per sample.
std::string trajectory_to_csv(const Trajectory& trajectory);
// Its parts: the comment and column lines, and one row.
std::string trajectory_csv_header();
void append_trajectory_csv_row(std::string& out, const TrajectorySample& sample);

json solver_to_json(const SolverOptions& solver);
SolverOptions solver_from_json(const json& doc, const SolverOptions& base, const std::string& where = "solver");
// `transitions` of a request or result (docs/method.md §14): "paper" or "smooth"; DocumentError
// naming `path` otherwise.
const char* transitions_name(Transitions t);
Transitions transitions_from_json(const json& doc, const std::string& path = "transitions");

// `gaitsynth.result/1`: the result plus everything needed to re-create the gait (robot, limits,
// coulomb_friction, solver), so a stored result alone can be re-sampled or used as a warm start.
json result_to_json(const OptimizeRequest& request, const OptimizeResult& result);

struct StoredGait {
  OptimizeRequest request;
  OptimizeResult result;
};
StoredGait result_from_json(const json& doc);

// Evaluator and trajectory of a stored gait (exact friction on the verification grid).
Trajectory trajectory_of(const StoredGait& gait, int half_steps, double dt);

json sweep_to_json(bool coulomb_friction, const std::vector<json>& result_documents);

// A number as messages and tables print it: 10 significant digits, no trailing zeros.
std::string number_text(double v);
// Every digit a double needs to read back as itself (17 significant): URDF values, cache keys.
std::string exact_number_text(double v);

// Number helpers with path-naming errors, shared by the server's request parsing.
double require_number(const json& doc, const std::string& path, double min, double max, const char* unit = "");
void reject_unknown_fields(const json& object, std::initializer_list<const char*> allowed, const std::string& where);

// Markdown table of every robot and limits field (name, unit, default, range): the README's source.
std::string field_table_markdown();
// The same table as JSON, for GET /v1/limits: [{document, path, unit, default, min, max,
// description}] for every robot and limits field, and the default motor template.
json field_table_json();
json default_torque_template_json();

}  // namespace gaitsynth::io
