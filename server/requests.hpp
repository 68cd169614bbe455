// Parsing and validation of everything a client sends: job and sweep bodies (docs/api.md §4), query
// strings, job ids and page tokens. Pure functions of their input (no I/O, no server state) so the
// libFuzzer target (tests/scripts/server_fuzz.sh) can drive them directly. Every rejection is an
// ApiError whose `field` names the offending value: a body path ("limits.torque_template[1][0]")
// or a query parameter name.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/optimizer.hpp"
#include "server/job.hpp"
#include "server/problem.hpp"

namespace gaitsynth::server {

using json = nlohmann::json;
// The same type as httplib::Params, so the HTTP layer passes `req.params` straight in.
using QueryParams = std::multimap<std::string, std::string>;

// What a request may ask for; the server fills these from its configuration (config.hpp).
struct RequestLimits {
  double default_time_limit_s = 60;  // solver.time_limit_s when the request gives none
  double max_time_limit_s = 300;     // largest solver.time_limit_s accepted
  int max_multistart = 8;            // largest solver.multistart accepted
  int max_iterations = 10000;        // largest solver.max_iterations accepted
  int max_sweep_speeds = 40;         // speeds per sweep
  int max_study_cells = 10000;       // cells (optimizations) per study
  double min_speed = 0.01, max_speed = 3.0;  // m/s
  int max_json_depth = 16;           // nesting of objects/arrays in a body
  int max_half_steps = 20;           // trajectory, frames, plots
  double min_dt = 0.001, max_dt = 0.1;  // trajectory sampling step, s
  long max_samples = 20000;          // samples in one trajectory (half steps × samples per half step)
  int max_image_size = 1920;         // px, width and height of a PNG or GIF
  int max_gif_half_steps = 8;        // half steps in an animation
  int max_page_size = 100;
  int max_simulation_half_steps = 40;  // half_steps of one simulation (POST /v1/jobs/{id}/simulations)
  double max_simulated_time_s = 120;   // simulated seconds of one simulation (its max_time)
};

// A validated job or sweep request.
struct JobRequest {
  JobKind kind = JobKind::kOptimize;
  OptimizeRequest request;     // for a sweep: the common options, `speed` = the first speed
  std::vector<double> speeds;  // a sweep's speeds, strictly increasing
  std::string warm_start;      // id of the job to start from, empty for none
  json document;               // the body as submitted
};

// Parses a JSON body strictly: malformed JSON, duplicate keys, nesting deeper than `max_depth` and
// numbers out of double range are rejected with the path where they occur.
json parse_json_body(std::string_view body, int max_depth);

// Body of POST /v1/jobs (`kind` optimize) or POST /v1/sweeps (`kind` sweep).
JobRequest parse_job_request(std::string_view body, JobKind kind, const RequestLimits& limits);
// The same from an already parsed document (stored requests are re-read through this on start-up).
JobRequest job_request_from_json(const json& doc, JobKind kind, const RequestLimits& limits);

// Query of GET /v1/jobs/{id}/trajectory.
struct TrajectoryQuery {
  int half_steps = 2;
  double dt = 0.005;
  bool csv = false;
  std::optional<int> point;  // sweeps: which speed (index into the sweep's points)
};
TrajectoryQuery parse_trajectory_query(const QueryParams& params, const RequestLimits& limits);

// Query of the image endpoints: animation.gif, frames/{k}.png, plots/{name}.png.
enum class ImageKind { kAnimation, kFrame, kPlot };
struct ImageQuery {
  int width = 640, height = 480;
  int half_steps = 2;
  double dt = 0.005;
  std::optional<int> point;
};
ImageQuery parse_image_query(const QueryParams& params, ImageKind kind, const RequestLimits& limits);

// About how many samples a trajectory of `half_steps` half steps sampled every `dt` has.
double expected_samples(int half_steps, double dt, double half_step_duration);
// Refuses a trajectory of more than `limits.max_samples` samples for a half step lasting
// `half_step_duration` seconds (names `dt` as the field to change).
void check_sample_count(int half_steps, double dt, double half_step_duration, const RequestLimits& limits);

// Query of GET /v1/jobs.
struct ListQuery {
  int page_size = 20;
  std::optional<std::int64_t> before_seq;  // from page_token: list jobs older than this one
  std::vector<JobStatus> statuses;         // empty: all
};
ListQuery parse_list_query(const QueryParams& params, const RequestLimits& limits);

// Opaque page tokens ("p" + base-36 of the last job's seq, with a check letter).
std::string encode_page_token(std::int64_t seq);
std::optional<std::int64_t> decode_page_token(std::string_view token);

// Job ids: 32 lowercase hex digits.
bool is_valid_job_id(std::string_view id);

// Frame index in "frames/{k}.png": decimal, no sign, no leading zeros beyond "0".
std::optional<int> parse_frame_index(std::string_view text);

// The first `max` bytes of `text`, made printable, for echoing client text in an error message.
std::string quoted_excerpt(std::string_view text, std::size_t max = 40);

}  // namespace gaitsynth::server
