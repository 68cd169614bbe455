// libFuzzer target for the server's request parsing and validation (server/requests.cpp): job
// and sweep bodies, query strings, page tokens, ids, and the settings of a simulation request
// (server/simulation_settings.cpp, sim/simulation_io.cpp). The first byte picks what the rest is fed
// to. Anything but an ApiError with a 4xx status escaping a parser is a bug (it would be a 500).
// Built and run by tests/scripts/server_fuzz.sh.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "server/http_util.hpp"
#include "server/problem.hpp"
#include "server/requests.hpp"
#include "server/simulation_settings.hpp"
#include "sim/simulation_io.hpp"

using namespace gaitsynth::server;

namespace {

// "a=1&b=2" → {a: 1, b: 2}, as cpp-httplib would hand them over (no decoding needed here).
QueryParams split_query(std::string_view text) {
  QueryParams params;
  while (!text.empty()) {
    const auto amp = text.find('&');
    const std::string_view item = text.substr(0, amp);
    const auto eq = item.find('=');
    params.emplace(std::string(item.substr(0, eq)), eq == std::string_view::npos ? "" : std::string(item.substr(eq + 1)));
    if (amp == std::string_view::npos) break;
    text.remove_prefix(amp + 1);
  }
  return params;
}

void require(bool condition) {
  if (!condition) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  static const RequestLimits limits;
  const std::string_view rest(reinterpret_cast<const char*>(data + 1), size - 1);
  try {
    switch (data[0] % 7) {
      case 0: {
        const JobRequest r = parse_job_request(rest, JobKind::kOptimize, limits);
        require(r.document.is_object());
        require(r.request.speed >= limits.min_speed && r.request.speed <= limits.max_speed);
        require(r.request.solver.time_limit_s <= limits.max_time_limit_s);
        require(r.warm_start.empty() || is_valid_job_id(r.warm_start));
        break;
      }
      case 1: {
        const JobRequest r = parse_job_request(rest, JobKind::kSweep, limits);
        require(!r.speeds.empty() && r.speeds.size() <= static_cast<std::size_t>(limits.max_sweep_speeds));
        for (std::size_t i = 1; i < r.speeds.size(); ++i) require(r.speeds[i] > r.speeds[i - 1]);
        break;
      }
      case 2: {
        const TrajectoryQuery q = parse_trajectory_query(split_query(rest), limits);
        require(q.half_steps >= 1 && q.half_steps <= limits.max_half_steps);
        require(q.dt >= limits.min_dt && q.dt <= limits.max_dt);
        check_sample_count(q.half_steps, q.dt, 1.0, limits);
        break;
      }
      case 3: {
        const ListQuery q = parse_list_query(split_query(rest), limits);
        require(q.page_size >= 1 && q.page_size <= limits.max_page_size);
        break;
      }
      case 4: {
        const ImageQuery q = parse_image_query(split_query(rest), static_cast<ImageKind>(size % 3), limits);
        require(q.width >= 32 && q.width <= limits.max_image_size && q.height >= 32 && q.height <= limits.max_image_size);
        break;
      }
      case 5: {
        if (const auto seq = decode_page_token(rest)) require(encode_page_token(*seq) == rest);
        (void)is_valid_job_id(rest);
        (void)parse_frame_index(rest);
        require(if_none_match(strong_etag(rest), strong_etag(rest)));
        (void)if_none_match(rest, strong_etag(rest));
        (void)quoted_excerpt(rest);
        break;
      }
      case 6: {
        // the body of POST /v1/jobs/{id}/simulations, read as the route reads it, for a gait of
        // 0.94 s per half step (the 0.3 m/s optimum) or, by the length's parity, of an unknown one
        const double half_step = size % 2 ? 0.94 : std::nan("");
        const gaitsynth::sim::SimulationSettings s =
            stored_simulation_settings(parse_json_body(rest, limits.max_json_depth), limits, half_step);
        require(s.half_steps >= 1 && s.half_steps <= limits.max_simulation_half_steps);
        require(s.max_time > 0 && s.max_time <= limits.max_simulated_time_s);
        require(s.max_time / s.timestep <= kMaxSimulationPhysicsSteps);
        for (const gaitsynth::sim::Push& p : s.pushes) require(p.time <= s.max_time);
        // what the report echoes must be readable back to the same settings
        const gaitsynth::sim::SimulationSettings back =
            gaitsynth::sim::settings_from_json(gaitsynth::sim::settings_to_json(s), gaitsynth::sim::SimulationSettings{});
        require(back.half_steps == s.half_steps && back.max_time == s.max_time && back.pushes.size() == s.pushes.size());
        break;
      }
    }
  } catch (const ApiError& e) {
    require(e.status() >= 400 && e.status() < 500);
    require(e.what()[0] != '\0');
    (void)problem_json(e.status(), e.code(), e.what(), e.field(), "/fuzz");
  }
  return 0;
}
