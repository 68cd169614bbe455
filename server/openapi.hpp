// GET /openapi.json: an OpenAPI 3.1 description of every route (routes.hpp), with the schemas of
// the request and response documents and this server's limits.
#pragma once

#include <nlohmann/json.hpp>

#include "server/config.hpp"

namespace gaitsynth::server {

nlohmann::json openapi_document(const ServerConfig& config);

}  // namespace gaitsynth::server
