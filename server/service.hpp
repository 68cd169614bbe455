// `gaitsynth serve`: opens the storage, recovers interrupted jobs, starts the workers and the HTTP
// server, and on SIGTERM/SIGINT stops accepting, handles running jobs per --shutdown, flushes
// the database and returns 0.
#pragma once

#include "server/config.hpp"

namespace gaitsynth::server {

// Blocks until a signal stops the service. Returns the process exit code: 0 after a graceful
// stop, 1 when the service could not start or stopped on an error (the reason is logged and
// thrown as std::runtime_error when it happens before the service runs).
int run_service(ServerConfig config);

}  // namespace gaitsynth::server
