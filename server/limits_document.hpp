// GET /v1/limits: what this server accepts, so that a client builds its form from it instead of
// finding the limits by being refused. The request limits come from the server's configuration
// (server/config.cpp), every robot and limits field (unit, default, range) from the documents'
// field table (engine/io).
#pragma once

#include <nlohmann/json.hpp>

#include "server/requests.hpp"

namespace gaitsynth::server {

inline constexpr const char* kServerLimitsSchema = "gaitsynth.server_limits/1";

nlohmann::json limits_document(const RequestLimits& limits);

}  // namespace gaitsynth::server
