#include "server/requests.hpp"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <set>
#include <stdexcept>

#include "engine/io/documents.hpp"

namespace gaitsynth::server {

namespace {


// Where the parser is inside the document, for error messages and the duplicate-key check.
struct Frame {
  bool array = false;
  long index = 0;           // arrays: index of the element being parsed
  std::string key;          // objects: the key whose value is being parsed
  std::set<std::string> keys;
};

std::string path_of(const std::vector<Frame>& frames) {
  std::string path;
  for (const Frame& f : frames) {
    if (f.array) {
      path += "[" + std::to_string(f.index) + "]";
    } else if (!f.key.empty()) {
      if (!path.empty()) path += ".";
      path += f.key;
    }
  }
  return path;
}

// After a complete value inside an array, move on to the next element.
void advance(std::vector<Frame>& frames) {
  if (!frames.empty() && frames.back().array) ++frames.back().index;
}

// Strip nlohmann's "[json.exception.parse_error.101] parse error at line 1, column 7: " prefix
// down to what went wrong, keeping the position.
std::string json_error_text(const std::exception& e) {
  std::string s = e.what();
  const auto bracket = s.find("] ");
  if (s.rfind("[json.exception.", 0) == 0 && bracket != std::string::npos) s = s.substr(bracket + 2);
  return s;
}

void require_object(const json& v, const std::string& path) {
  if (!v.is_object()) throw bad_field(path, std::string("must be a JSON object, got ") + v.type_name());
}

// "speed: must be ..." → "speed"; messages without a leading path give no field.
std::string field_of_message(const std::string& message) {
  const auto colon = message.find(": ");
  if (colon == std::string::npos || colon == 0 || colon > 80) return "";
  for (char c : message.substr(0, colon))
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '.' || c == '[' || c == ']')) return "";
  return message.substr(0, colon);
}

// --- query strings -----------------------------------------------------------------------------

void reject_unknown_params(const QueryParams& params, std::initializer_list<const char*> allowed) {
  std::string previous;
  for (const auto& [key, value] : params) {
    bool known = false;
    for (const char* a : allowed) known = known || key == a;
    if (!known) throw ApiError(400, "unknown_parameter", quoted_excerpt(key) + ": unknown query parameter", key);
    if (key == previous) throw ApiError(400, "invalid_parameter", key + ": given more than once", key);
    previous = key;
  }
}

const std::string* param(const QueryParams& params, const char* key) {
  const auto it = params.find(key);
  return it == params.end() ? nullptr : &it->second;
}

long long parse_integer_text(const std::string& text, const char* key, long long min, long long max) {
  if (text.empty() || text.size() > 12) throw ApiError(400, "invalid_parameter", std::string(key) + ": must be an integer", key);
  long long v = 0;
  for (char c : text) {
    if (c < '0' || c > '9')
      throw ApiError(400, "invalid_parameter", std::string(key) + ": must be an integer, got " + quoted_excerpt(text), key);
    v = v * 10 + (c - '0');
  }
  if (v < min || v > max)
    throw ApiError(400, "invalid_parameter",
                   std::string(key) + ": must be in [" + std::to_string(min) + ", " + std::to_string(max) + "], got " +
                       std::to_string(v),
                   key);
  return v;
}

double parse_number_text(const std::string& text, const char* key, double min, double max, const char* unit) {
  const auto fail = [&](const std::string& what) { return ApiError(400, "invalid_parameter", std::string(key) + ": " + what, key); };
  if (text.empty() || text.size() > 32) throw fail("must be a number");
  // Decimal notation only: no hex floats, no "inf"/"nan", no spaces.
  for (char c : text)
    if (!((c >= '0' && c <= '9') || c == '.' || c == '-' || c == '+' || c == 'e' || c == 'E'))
      throw fail("must be a decimal number, got " + quoted_excerpt(text));
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (end != text.c_str() + text.size()) throw fail("must be a decimal number, got " + quoted_excerpt(text));
  if (!std::isfinite(v) || errno == ERANGE) throw fail("must be a finite number");
  if (v < min || v > max)
    throw fail("must be in [" + io::number_text(min) + ", " + io::number_text(max) + "] " + unit + ", got " + io::number_text(v));
  return v;
}

}  // namespace

std::string quoted_excerpt(std::string_view text, std::size_t max) {
  std::string out = "\"";
  for (std::size_t i = 0; i < text.size() && i < max; ++i) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    out += (c >= 0x20 && c < 0x7f && c != '"' && c != '\\') ? static_cast<char>(c) : '?';
  }
  if (text.size() > max) out += "...";
  return out + "\"";
}

json parse_json_body(std::string_view body, int max_depth) {
  if (body.empty()) throw ApiError(400, "malformed_json", "the request body is empty; a JSON object is expected");
  std::vector<Frame> frames;
  const json::parser_callback_t callback = [&](int depth, json::parse_event_t event, json& parsed) -> bool {
    switch (event) {
      case json::parse_event_t::object_start:
      case json::parse_event_t::array_start:
        if (depth >= max_depth)
          throw ApiError(400, "malformed_json", "nesting deeper than " + std::to_string(max_depth) + " levels",
                         path_of(frames));
        frames.emplace_back();
        frames.back().array = event == json::parse_event_t::array_start;
        break;
      case json::parse_event_t::key: {
        Frame& f = frames.back();
        f.key = parsed.get<std::string>();
        if (!f.keys.insert(f.key).second)
          throw ApiError(400, "malformed_json", path_of(frames) + ": duplicate key", path_of(frames));
        break;
      }
      case json::parse_event_t::object_end:
      case json::parse_event_t::array_end:
        frames.pop_back();
        advance(frames);
        break;
      case json::parse_event_t::value:
        advance(frames);
        break;
    }
    return true;
  };
  try {
    return json::parse(body.begin(), body.end(), callback, /*allow_exceptions=*/true, /*ignore_comments=*/false);
  } catch (const ApiError&) {
    throw;
  } catch (const json::exception& e) {
    const std::string path = path_of(frames);
    throw ApiError(400, "malformed_json",
                   (path.empty() ? std::string("the body is not valid JSON: ") : path + ": not valid JSON: ") +
                       json_error_text(e),
                   path);
  }
}

JobRequest job_request_from_json(const json& doc, JobKind kind, const RequestLimits& limits) {
  JobRequest out;
  out.kind = kind;
  out.document = doc;
  require_object(doc, "");
  const bool sweep = kind == JobKind::kSweep;
  try {
    if (sweep)
      io::reject_unknown_fields(doc, {"speeds", "robot", "coulomb_friction", "limits", "solver", "warm_start", "transitions"}, "");
    else if (kind == JobKind::kStudyCell)  // a cell of a study: where it sits in its study (server/studies.cpp)
      io::reject_unknown_fields(doc, {"speed", "robot", "coulomb_friction", "limits", "solver", "study", "transitions"}, "");
    else
      io::reject_unknown_fields(doc, {"speed", "robot", "coulomb_friction", "limits", "solver", "warm_start", "transitions"}, "");

    OptimizeRequest& r = out.request;
    // speed / speeds
    if (sweep) {
      const auto it = doc.find("speeds");
      if (it == doc.end()) throw bad_field("speeds", "missing (an array of speeds in m/s)");
      if (!it->is_array() || it->empty() || it->size() > static_cast<std::size_t>(limits.max_sweep_speeds))
        throw bad_field("speeds", "must be an array of 1 to " + std::to_string(limits.max_sweep_speeds) + " speeds");
      for (std::size_t i = 0; i < it->size(); ++i) {
        const std::string path = "speeds[" + std::to_string(i) + "]";
        const double v = io::require_number((*it)[i], path, limits.min_speed, limits.max_speed, "m/s");
        if (!out.speeds.empty() && v <= out.speeds.back())
          throw bad_field(path, "speeds must increase strictly, got " + io::number_text(v) + " after " +
                                    io::number_text(out.speeds.back()));
        out.speeds.push_back(v);
      }
      r.speed = out.speeds.front();
    } else {
      const auto it = doc.find("speed");
      if (it == doc.end()) throw bad_field("speed", "missing (the desired average speed in m/s)");
      r.speed = io::require_number(*it, "speed", limits.min_speed, limits.max_speed, "m/s");
    }

    // robot, limits: partial documents over the defaults
    r.robot = rabbit();
    if (const auto it = doc.find("robot"); it != doc.end()) r.robot = io::robot_from_json(*it, rabbit(), "robot");
    r.limits = default_limits();
    if (const auto it = doc.find("limits"); it != doc.end()) r.limits = io::limits_from_json(*it, default_limits(), "limits");

    if (const auto it = doc.find("coulomb_friction"); it != doc.end()) {
      if (!it->is_boolean()) throw bad_field("coulomb_friction", std::string("must be true or false, got ") + it->type_name());
      r.coulomb_friction = it->get<bool>();
    }
    if (const auto it = doc.find("transitions"); it != doc.end()) r.transitions = io::transitions_from_json(*it, "transitions");

    // solver: the engine's own validation, then the server's caps on what costs time
    SolverOptions base;
    base.time_limit_s = std::min(limits.default_time_limit_s, limits.max_time_limit_s);
    r.solver = base;
    if (const auto it = doc.find("solver"); it != doc.end()) {
      r.solver = io::solver_from_json(*it, base, "solver");
      if (r.solver.time_limit_s > limits.max_time_limit_s)
        throw bad_field("solver.time_limit_s", "must be at most " + io::number_text(limits.max_time_limit_s) +
                                                   " s on this server, got " + io::number_text(r.solver.time_limit_s));
      if (r.solver.multistart > limits.max_multistart)
        throw bad_field("solver.multistart", "must be at most " + std::to_string(limits.max_multistart) +
                                                 " on this server, got " + std::to_string(r.solver.multistart));
      if (r.solver.max_iterations > limits.max_iterations)
        throw bad_field("solver.max_iterations", "must be at most " + std::to_string(limits.max_iterations) +
                                                     " on this server, got " + std::to_string(r.solver.max_iterations));
    }

    if (const auto it = doc.find("warm_start"); it != doc.end()) {
      if (!it->is_string() || !is_valid_job_id(it->get<std::string>()))
        throw bad_field("warm_start", "must be the id of a finished job (32 hexadecimal digits)");
      out.warm_start = it->get<std::string>();
    }
  } catch (const io::DocumentError& e) {
    throw ApiError(400, "invalid_field", e.text(), e.path());
  }

  // what only the engine knows (robot able to reach the ground, ...)
  for (double v : sweep ? out.speeds : std::vector<double>{out.request.speed}) {
    OptimizeRequest check = out.request;
    check.speed = v;
    try {
      validate_request(check);
    } catch (const std::invalid_argument& e) {
      const std::string message = e.what();
      throw ApiError(400, "invalid_request", message, field_of_message(message));
    }
  }
  return out;
}

JobRequest parse_job_request(std::string_view body, JobKind kind, const RequestLimits& limits) {
  return job_request_from_json(parse_json_body(body, limits.max_json_depth), kind, limits);
}

TrajectoryQuery parse_trajectory_query(const QueryParams& params, const RequestLimits& limits) {
  reject_unknown_params(params, {"half_steps", "dt", "format", "point"});
  TrajectoryQuery q;
  if (const std::string* v = param(params, "half_steps"))
    q.half_steps = static_cast<int>(parse_integer_text(*v, "half_steps", 1, limits.max_half_steps));
  if (const std::string* v = param(params, "dt")) q.dt = parse_number_text(*v, "dt", limits.min_dt, limits.max_dt, "s");
  if (const std::string* v = param(params, "format")) {
    if (*v != "json" && *v != "csv")
      throw ApiError(400, "invalid_parameter", "format: must be \"json\" or \"csv\", got " + quoted_excerpt(*v), "format");
    q.csv = *v == "csv";
  }
  if (const std::string* v = param(params, "point")) q.point = static_cast<int>(parse_integer_text(*v, "point", 0, 100000));
  return q;
}

ImageQuery parse_image_query(const QueryParams& params, ImageKind kind, const RequestLimits& limits) {
  reject_unknown_params(params, {"width", "height", "half_steps", "dt", "point"});
  ImageQuery q;
  if (const std::string* v = param(params, "width"))
    q.width = static_cast<int>(parse_integer_text(*v, "width", 32, limits.max_image_size));
  if (const std::string* v = param(params, "height"))
    q.height = static_cast<int>(parse_integer_text(*v, "height", 32, limits.max_image_size));
  const int max_half_steps = kind == ImageKind::kAnimation ? limits.max_gif_half_steps : limits.max_half_steps;
  if (const std::string* v = param(params, "half_steps"))
    q.half_steps = static_cast<int>(parse_integer_text(*v, "half_steps", 1, max_half_steps));
  if (const std::string* v = param(params, "dt")) q.dt = parse_number_text(*v, "dt", limits.min_dt, limits.max_dt, "s");
  if (const std::string* v = param(params, "point")) q.point = static_cast<int>(parse_integer_text(*v, "point", 0, 100000));
  return q;
}

double expected_samples(int half_steps, double dt, double half_step_duration) {
  // Each of the two phases is sampled every dt and at both of its ends.
  const double per_half_step = (std::isfinite(half_step_duration) ? half_step_duration : 0) / dt + 4;
  return half_steps * per_half_step;
}

void check_sample_count(int half_steps, double dt, double half_step_duration, const RequestLimits& limits) {
  const double samples = expected_samples(half_steps, dt, half_step_duration);
  if (samples > static_cast<double>(limits.max_samples))
    throw ApiError(400, "invalid_parameter",
                   "dt: " + io::number_text(dt) + " s over " + std::to_string(half_steps) + " half steps of " +
                       io::number_text(half_step_duration) + " s gives about " + std::to_string(static_cast<long>(samples)) +
                       " samples; at most " + std::to_string(limits.max_samples) + " (raise dt or lower half_steps)",
                   "dt");
}

ListQuery parse_list_query(const QueryParams& params, const RequestLimits& limits) {
  reject_unknown_params(params, {"page_size", "page_token", "status"});
  ListQuery q;
  if (const std::string* v = param(params, "page_size"))
    q.page_size = static_cast<int>(parse_integer_text(*v, "page_size", 1, limits.max_page_size));
  if (const std::string* v = param(params, "page_token")) {
    q.before_seq = decode_page_token(*v);
    if (!q.before_seq)
      throw ApiError(400, "invalid_parameter", "page_token: not a token this server issued", "page_token");
  }
  if (const std::string* v = param(params, "status")) {
    // one status or a comma-separated list
    std::size_t start = 0;
    while (start <= v->size()) {
      const std::size_t comma = std::min(v->find(',', start), v->size());
      const std::string item = v->substr(start, comma - start);
      const auto st = parse_status(item);
      if (!st)
        throw ApiError(400, "invalid_parameter",
                       "status: " + quoted_excerpt(item) + " is not one of queued, running, succeeded, failed, cancelled",
                       "status");
      q.statuses.push_back(*st);
      start = comma + 1;
    }
  }
  return q;
}

namespace {
constexpr std::uint64_t kTokenMask = 0x5bd1e9955bd1e995ULL;
constexpr const char* kDigits = "0123456789abcdefghijklmnopqrstuvwxyz";
char token_check(std::uint64_t x) { return kDigits[(x * 2654435761ULL >> 7) % 36]; }
}  // namespace

std::string encode_page_token(std::int64_t seq) {
  std::uint64_t x = static_cast<std::uint64_t>(seq) ^ kTokenMask;
  std::string digits;
  do {
    digits.insert(digits.begin(), kDigits[x % 36]);
    x /= 36;
  } while (x);
  return "p" + digits + token_check(static_cast<std::uint64_t>(seq));
}

std::optional<std::int64_t> decode_page_token(std::string_view token) {
  if (token.size() < 3 || token.size() > 16 || token[0] != 'p') return std::nullopt;
  unsigned __int128 x = 0;
  for (std::size_t i = 1; i + 1 < token.size(); ++i) {
    const char c = token[i];
    int d;
    if (c >= '0' && c <= '9') d = c - '0';
    else if (c >= 'a' && c <= 'z') d = c - 'a' + 10;
    else return std::nullopt;
    x = x * 36 + d;
    if (x > UINT64_MAX) return std::nullopt;
  }
  const std::uint64_t seq = static_cast<std::uint64_t>(x) ^ kTokenMask;
  if (seq > static_cast<std::uint64_t>(INT64_MAX) || token_check(seq) != token.back()) return std::nullopt;
  if (encode_page_token(static_cast<std::int64_t>(seq)) != token) return std::nullopt;  // one spelling per token
  return static_cast<std::int64_t>(seq);
}

bool is_valid_job_id(std::string_view id) {
  if (id.size() != 32) return false;
  for (char c : id)
    if (!((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'))) return false;
  return true;
}

std::optional<int> parse_frame_index(std::string_view text) {
  if (text.empty() || text.size() > 6) return std::nullopt;
  if (text.size() > 1 && text[0] == '0') return std::nullopt;
  int v = 0;
  for (char c : text) {
    if (c < '0' || c > '9') return std::nullopt;
    v = v * 10 + (c - '0');
  }
  return v;
}

}  // namespace gaitsynth::server
