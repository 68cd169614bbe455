#include "engine/io/study_document.hpp"

#include <cmath>
#include <cstdio>
#include <sstream>

#include "engine/decimal.hpp"
#include "engine/io/documents.hpp"

namespace gaitsynth::io {

namespace {

std::string joined(const std::vector<FieldProblem>& problems) {
  std::string out;
  for (const FieldProblem& p : problems) out += (out.empty() ? "" : "; ") + (p.field.empty() ? p.message : p.field + ": " + p.message);
  return out;
}

// "links.torso.mass" → [links, torso, mass]; "torque_template[0][1]" → [torque_template, 0, 1]
// (an index is a token that starts with '['). Empty on a malformed path.
std::vector<std::string> path_tokens(const std::string& path) {
  std::vector<std::string> out;
  std::size_t i = 0;
  while (i < path.size()) {
    if (path[i] == '[') {
      const std::size_t close = path.find(']', i);
      if (close == std::string::npos || close == i + 1) return {};
      const std::string digits = path.substr(i + 1, close - i - 1);
      for (char c : digits)
        if (c < '0' || c > '9') return {};
      if (digits.size() > 6) return {};
      out.push_back("[" + digits);
      i = close + 1;
      if (i < path.size() && path[i] == '.') ++i;
      continue;
    }
    std::size_t end = i;
    while (end < path.size() && path[end] != '.' && path[end] != '[') ++end;
    if (end == i) return {};
    out.push_back(path.substr(i, end - i));
    i = end;
    if (i < path.size() && path[i] == '.') {
      ++i;
      if (i == path.size()) return {};
    }
  }
  return out;
}

double rounded12(double v) { return rounded_to_digits(v, 12); }

// An array of numbers, or {from, to, steps}; problems go to `problems` under `where`.
std::vector<double> read_values(const json& holder, const std::string& where, const StudyLimits& limits,
                                std::vector<FieldProblem>& problems, bool is_axis) {
  std::vector<double> out;
  const std::size_t before = problems.size();
  const auto problem = [&](const std::string& field, const std::string& message) { problems.push_back({field, message}); };
  if (holder.is_array()) {
    if (holder.empty() || holder.size() > static_cast<std::size_t>(limits.max_values)) {
      problem(where, "must hold 1 to " + std::to_string(limits.max_values) + " numbers, got " + std::to_string(holder.size()));
      return {};
    }
    for (std::size_t k = 0; k < holder.size(); ++k) {
      const std::string path = where + "[" + std::to_string(k) + "]";
      if (!holder[k].is_number()) problem(path, std::string("must be a number, got ") + holder[k].type_name());
      else if (!std::isfinite(holder[k].get<double>())) problem(path, "must be a finite number");
      else out.push_back(holder[k].get<double>());
    }
    return problems.size() == before ? out : std::vector<double>{};
  }
  // {from, to, steps}: inside an axis the three sit next to "field"; for speeds in an object
  const std::string prefix = is_axis ? where.substr(0, where.rfind('.')) : where;
  const auto number = [&](const char* key, double& v) {
    const std::string path = prefix + "." + key;
    if (!holder.contains(key)) return problem(path, "missing");
    const json& x = holder[key];
    if (!x.is_number()) return problem(path, std::string("must be a number, got ") + x.type_name());
    v = x.get<double>();
    if (!std::isfinite(v)) problem(path, "must be a finite number");
  };
  double from = 0, to = 0, steps = 0;
  number("from", from);
  number("to", to);
  number("steps", steps);
  if (problems.size() != before) return {};
  if (steps != std::floor(steps) || steps < 1 || steps > limits.max_values) {
    problem(prefix + ".steps", "must be an integer from 1 to " + std::to_string(limits.max_values) + ", got " + number_text(steps));
    return {};
  }
  if (steps == 1 && from != to) {
    problem(prefix + ".steps", "1 step takes from = to; got from " + number_text(from) + " and to " + number_text(to));
    return {};
  }
  out = value_grid(from, to, static_cast<int>(steps));
  for (double v : out)
    if (!std::isfinite(v)) {
      problem(prefix, "the range gives a value that is not a finite number");
      return {};
    }
  return out;
}

}  // namespace

StudySpecError::StudySpecError(std::vector<FieldProblem> problems)
    : std::runtime_error(joined(problems)), problems_(std::move(problems)) {}

long StudySpec::cell_count() const {
  long n = static_cast<long>(speeds.size());
  for (const StudyAxis& a : axes) n *= static_cast<long>(a.values.size());
  return n;
}

std::vector<int> StudySpec::shape() const {
  std::vector<int> s;
  for (const StudyAxis& a : axes) s.push_back(static_cast<int>(a.values.size()));
  s.push_back(static_cast<int>(speeds.size()));
  return s;
}

std::vector<double> value_grid(double from, double to, int steps) {
  std::vector<double> out;
  if (steps < 1) return out;
  if (steps == 1) return {rounded12(from)};
  for (int i = 0; i < steps; ++i) {
    // by index, the last exactly `to`: no accumulated rounding
    const double v = i == steps - 1 ? to : from + (to - from) * static_cast<double>(i) / static_cast<double>(steps - 1);
    out.push_back(rounded12(v));
  }
  return out;
}

void apply_field_path(json& documents, const std::string& path, double value, const std::string& where) {
  const std::vector<std::string> tokens = path_tokens(path);
  if (tokens.size() < 2 || (tokens[0] != "robot" && tokens[0] != "limits"))
    throw DocumentError(where, "\"" + path.substr(0, 80) +
                                   "\" is not a field path of the robot or limits documents (e.g. robot.links.torso.mass, "
                                   "limits.torque_template[0][1])");
  json* node = &documents;
  std::string walked;
  for (const std::string& t : tokens) {
    const bool index = t[0] == '[';
    if (index) {
      const std::size_t k = std::stoul(t.substr(1));
      if (!node->is_array() || k >= node->size())
        throw DocumentError(where, "unknown field " + path + ": " + walked +
                                       (node->is_array() ? " has " + std::to_string(node->size()) + " entries"
                                                         : " is not an array"));
      node = &(*node)[k];
      walked += t + "]";
    } else {
      if (!node->is_object() || !node->contains(t))
        throw DocumentError(where, "unknown field " + path + (walked.empty() ? "" : " (" + walked + " has no field " + t + ")"));
      node = &(*node)[t];
      walked += (walked.empty() ? "" : ".") + t;
    }
  }
  if (!node->is_number())
    throw DocumentError(where, path + " is not a numeric field (it holds " + std::string(node->is_array()    ? "an array; name one entry, e.g. " + path + "[0][1]"
                        : node->is_object() ? "an object; name one of its fields"
                                            : std::string("a ") + node->type_name()) + ")");
  *node = value;
}

StudySpec study_spec_from_json(const json& doc, const StudyLimits& limits) {
  std::vector<FieldProblem> problems;
  const auto problem = [&](const std::string& field, const std::string& message) { problems.push_back({field, message}); };
  StudySpec spec;
  spec.document = doc;
  if (!doc.is_object()) throw StudySpecError({{"", std::string("the study must be a JSON object, got ") + doc.type_name()}});
  for (auto it = doc.begin(); it != doc.end(); ++it)
    if (it.key() != "schema" && it.key() != "base" && it.key() != "axes" && it.key() != "speeds" && it.key() != "name")
      problem(it.key(), "unknown field (a study has base, axes, speeds and name)");
  if (doc.contains("schema") && doc["schema"] != kStudySchema)
    problem("schema", std::string("must be \"") + kStudySchema + "\", got " + doc["schema"].dump().substr(0, 60));
  if (doc.contains("name") && (!doc["name"].is_string() || doc["name"].get<std::string>().size() > 200))
    problem("name", "must be a string of at most 200 characters");

  // base: the request every cell starts from
  Robot robot = rabbit();
  Limits lim = default_limits();
  if (doc.contains("base")) {
    const json& base = doc["base"];
    if (!base.is_object()) {
      problem("base", std::string("must be a JSON object, got ") + base.type_name());
    } else {
      spec.base = base;
      for (auto it = base.begin(); it != base.end(); ++it)
        if (it.key() != "robot" && it.key() != "limits" && it.key() != "coulomb_friction" && it.key() != "solver")
          problem("base." + it.key(), "unknown field (base has robot, limits, coulomb_friction and solver)");
      try {
        if (base.contains("robot")) robot = robot_from_json(base["robot"], rabbit(), "base.robot");
      } catch (const DocumentError& e) {
        problem(e.path(), e.text().substr(e.path().empty() ? 0 : e.path().size() + 2));
      }
      try {
        if (base.contains("limits")) lim = limits_from_json(base["limits"], default_limits(), "base.limits");
      } catch (const DocumentError& e) {
        problem(e.path(), e.text().substr(e.path().empty() ? 0 : e.path().size() + 2));
      }
      try {
        if (base.contains("solver")) solver_from_json(base["solver"], SolverOptions{}, "base.solver");
      } catch (const DocumentError& e) {
        problem(e.path(), e.text().substr(e.path().empty() ? 0 : e.path().size() + 2));
      }
      if (base.contains("coulomb_friction") && !base["coulomb_friction"].is_boolean())
        problem("base.coulomb_friction", std::string("must be true or false, got ") + base["coulomb_friction"].type_name());
    }
  }
  spec.robot = robot_to_json(robot);
  spec.limits = limits_to_json(lim);
  const json base_documents = {{"robot", spec.robot}, {"limits", spec.limits}};

  // axes
  if (!doc.contains("axes")) {
    problem("axes", "missing (an array of {field, values} or {field, from, to, steps})");
  } else if (!doc["axes"].is_array() || doc["axes"].size() > static_cast<std::size_t>(limits.max_axes)) {
    problem("axes", "must be an array of 0 to " + std::to_string(limits.max_axes) + " axes");
  } else {
    const json& axes = doc["axes"];
    for (std::size_t i = 0; i < axes.size(); ++i) {
      const std::string where = "axes[" + std::to_string(i) + "]";
      const json& a = axes[i];
      if (!a.is_object()) {
        problem(where, std::string("must be a JSON object, got ") + a.type_name());
        continue;
      }
      for (auto it = a.begin(); it != a.end(); ++it)
        if (it.key() != "field" && it.key() != "values" && it.key() != "from" && it.key() != "to" && it.key() != "steps")
          problem(where + "." + it.key(), "unknown field (an axis has field and values, or field, from, to and steps)");
      StudyAxis axis;
      bool usable = true;
      if (!a.contains("field") || !a["field"].is_string()) {
        problem(where + ".field", "missing (a field path such as robot.links.torso.mass)");
        usable = false;
      } else {
        axis.field = a["field"].get<std::string>();
        for (std::size_t j = 0; j < spec.axes.size(); ++j)
          if (spec.axes[j].field == axis.field) {
            problem(where + ".field", axis.field + " is already axes[" + std::to_string(j) + "]");
            usable = false;
          }
        if (usable) {
          json probe = base_documents;
          try {
            apply_field_path(probe, axis.field, 0, where + ".field");
          } catch (const DocumentError& e) {
            problem(e.path(), e.text().substr(e.path().size() + 2));
            usable = false;
          }
        }
      }
      const bool listed = a.contains("values");
      if (listed && (a.contains("from") || a.contains("to") || a.contains("steps"))) {
        problem(where, "give values, or from, to and steps, not both");
        continue;
      }
      if (listed && !a["values"].is_array()) {
        problem(where + ".values", std::string("must be an array of numbers, got ") + a["values"].type_name());
        continue;
      }
      axis.values = read_values(listed ? a["values"] : a, where + ".values", limits, problems, true);
      if (!usable || axis.values.empty()) continue;
      // each value through the documents' own checks (ranges, units, the template's order)
      for (std::size_t k = 0; k < axis.values.size(); ++k) {
        const std::string vpath = listed ? where + ".values[" + std::to_string(k) + "]" : where + ".from";
        json probe = base_documents;
        apply_field_path(probe, axis.field, axis.values[k], vpath);
        try {
          robot_from_json(probe["robot"], rabbit(), "robot");
          limits_from_json(probe["limits"], default_limits(), "limits");
        } catch (const DocumentError& e) {
          problem(vpath, number_text(axis.values[k]) + " is not a valid " + axis.field + ": " + e.text());
          if (!listed) break;
        }
      }
      spec.axes.push_back(std::move(axis));
    }
  }

  // speeds
  if (!doc.contains("speeds")) {
    problem("speeds", "missing (an array of speeds in m/s, or {from, to, steps})");
  } else if (!doc["speeds"].is_array() && !doc["speeds"].is_object()) {
    problem("speeds", std::string("must be an array of speeds in m/s or {from, to, steps}, got ") + doc["speeds"].type_name());
  } else {
    const bool listed = doc["speeds"].is_array();
    if (!listed)
      for (auto it = doc["speeds"].begin(); it != doc["speeds"].end(); ++it)
        if (it.key() != "from" && it.key() != "to" && it.key() != "steps") problem("speeds." + it.key(), "unknown field");
    spec.speeds = read_values(doc["speeds"], "speeds", limits, problems, false);
    for (std::size_t k = 0; k < spec.speeds.size(); ++k) {
      const double v = spec.speeds[k];
      const std::string path = listed ? "speeds[" + std::to_string(k) + "]" : "speeds";
      if (v < limits.min_speed || v > limits.max_speed)
        problem(path, "must be in [" + number_text(limits.min_speed) + ", " + number_text(limits.max_speed) + "] m/s, got " +
                          number_text(v));
      else if (k > 0 && v <= spec.speeds[k - 1])
        problem(path, "speeds must increase strictly, got " + number_text(v) + " after " + number_text(spec.speeds[k - 1]));
    }
  }

  if (problems.empty()) {
    // the product, without overflow
    double cells = static_cast<double>(spec.speeds.size());
    for (const StudyAxis& a : spec.axes) cells *= static_cast<double>(a.values.size());
    if (cells > static_cast<double>(limits.max_cells)) {
      std::string shape;
      for (const StudyAxis& a : spec.axes) shape += std::to_string(a.values.size()) + " × ";
      problem("axes", shape + std::to_string(spec.speeds.size()) + " speeds = " + number_text(cells) +
                          " cells; at most " + std::to_string(limits.max_cells) + " (the server's --max-study-cells)");
    }
  }
  if (problems.empty()) {
    // combinations the axes alone cannot show (a CoM beyond a shortened link, ...): every cell once
    for (const StudyCell& c : study_cells(spec)) {
      try {
        robot_from_json(c.robot, rabbit(), "robot");
        limits_from_json(c.limits, default_limits(), "limits");
      } catch (const DocumentError& e) {
        std::string at;
        for (std::size_t i = 0; i < spec.axes.size(); ++i)
          at += (at.empty() ? "" : ", ") + spec.axes[i].field + " = " + number_text(c.values[i]);
        problem("axes", "the cell " + at + " is not a valid robot: " + e.text());
        break;
      }
    }
  }
  if (!problems.empty()) throw StudySpecError(std::move(problems));
  return spec;
}

StudyCell study_cell(const StudySpec& spec, int index) {
  StudyCell c;
  c.index = index;
  const std::vector<int> shape = spec.shape();
  c.grid.assign(shape.size(), 0);
  int rest = index;
  for (std::size_t d = shape.size(); d-- > 0;) {
    c.grid[d] = rest % shape[d];
    rest /= shape[d];
  }
  json documents = {{"robot", spec.robot}, {"limits", spec.limits}};
  for (std::size_t i = 0; i < spec.axes.size(); ++i) {
    c.values.push_back(spec.axes[i].values[static_cast<std::size_t>(c.grid[i])]);
    apply_field_path(documents, spec.axes[i].field, c.values.back(), "axes[" + std::to_string(i) + "]");
  }
  c.speed = spec.speeds[static_cast<std::size_t>(c.grid.back())];
  c.robot = std::move(documents["robot"]);
  c.limits = std::move(documents["limits"]);
  return c;
}

std::vector<StudyCell> study_cells(const StudySpec& spec) {
  std::vector<StudyCell> out;
  const long n = spec.cell_count();
  out.reserve(static_cast<std::size_t>(n));
  for (long i = 0; i < n; ++i) out.push_back(study_cell(spec, static_cast<int>(i)));
  return out;
}

OptimizeRequest cell_request(const StudySpec& spec, const StudyCell& cell) {
  OptimizeRequest r;
  r.speed = cell.speed;
  r.robot = robot_from_json(cell.robot, rabbit(), "robot");
  r.limits = limits_from_json(cell.limits, default_limits(), "limits");
  r.coulomb_friction = spec.base.value("coulomb_friction", true);
  if (spec.base.contains("solver")) r.solver = solver_from_json(spec.base["solver"], SolverOptions{}, "base.solver");
  return r;
}

std::vector<int> neighbour_cells(const std::vector<int>& grid, const std::vector<int>& shape) {
  std::vector<int> out;
  if (grid.size() != shape.size() || grid.empty()) return out;
  const auto flat = [&](const std::vector<int>& g) {
    int index = 0;
    for (std::size_t d = 0; d < shape.size(); ++d) index = index * shape[d] + g[d];
    return index;
  };
  for (int distance = 1; distance <= 3; ++distance) {
    // the speed (the last coordinate) first: a sweep's neighbour; then one axis at a time
    for (std::size_t d = shape.size(); d-- > 0;) {
      for (int sign : {-1, 1}) {
        std::vector<int> g = grid;
        g[d] += sign * distance;
        if (g[d] < 0 || g[d] >= shape[d]) continue;
        out.push_back(flat(g));
      }
    }
  }
  return out;
}

OptimizeResult optimize_cell(OptimizeRequest request, const std::optional<Parameters>& warm,
                             const ProgressCallback& progress, const CancelToken* cancel) {
  request.warm_start = warm;
  OptimizeResult res = optimize(request, progress, cancel);
  if (!res.feasible && warm && !(cancel && cancel->is_cancelled())) {
    request.warm_start.reset();  // the neighbour's gait did not carry over: start afresh
    OptimizeResult fresh = optimize(request, progress, cancel);
    if (better(fresh, res)) res = fresh;
  }
  return res;
}

std::string study_cells_csv(const std::vector<std::string>& fields, const std::vector<StudyCellRow>& rows) {
  std::ostringstream out;
  out << kStudyCsvComment << "\n";
  out << "index";
  for (const std::string& f : fields) out << "," << f;
  out << ",speed,status,feasible,criterion,step_length,single_support_duration,double_support_duration,"
         "limiting_constraint,elapsed_s\n";
  // the shortest text that reads back as the same double
  const auto num = [](double v) { return json(v).dump(); };
  for (const StudyCellRow& r : rows) {
    out << r.index;
    for (double v : r.values) out << "," << number_text(v);
    out << "," << number_text(r.speed) << "," << r.status << ",";
    if (r.has_result) {
      out << (r.feasible ? "true" : "false") << "," << (std::isfinite(r.criterion) ? num(r.criterion) : "") << ","
          << num(r.step_length) << "," << num(r.ss_duration) << "," << num(r.ds_duration) << "," << r.limiting_constraint
          << "," << num(r.elapsed_s);
    } else {
      out << ",,,,,,";
    }
    out << "\n";
  }
  return out.str();
}

}  // namespace gaitsynth::io
