// Small HTTP helpers shared by the server's modules: strong ETags and If-None-Match matching,
// RFC 3339 timestamps.
#pragma once

#include <string>
#include <string_view>

#include "server/job.hpp"

namespace gaitsynth::server {

// A strong entity tag of `bytes` (128 bits of two FNV-1a hashes and the length), quoted.
std::string strong_etag(std::string_view bytes);

// Whether an If-None-Match header value matches `etag` (weak comparison, RFC 9110 §13.1.2:
// a list of tags or "*").
bool if_none_match(std::string_view header, std::string_view etag);

// "2024-05-01T12:00:00.123Z"; empty for 0.
std::string rfc3339(TimestampMs ms);

TimestampMs now_ms();

}  // namespace gaitsynth::server
