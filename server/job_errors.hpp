// What the job service refuses, in its own terms. It knows nothing of HTTP: the HTTP layer turns
// each kind into a status code in one place (http_reply.cpp, to_api_error).
#pragma once

#include <stdexcept>
#include <string>
#include <utility>

namespace gaitsynth::server {

enum class JobErrorKind {
  kNotFound,     // no such job
  kConflict,     // the job is in a state that does not allow it (running, finished, not ready)
  kQueueFull,    // the queue holds --queue-length jobs; retry later
  kUnavailable,  // the service is shutting down
  kBadRequest,   // the request names something unusable (e.g. a warm start without a gait)
};

class JobError : public std::runtime_error {
 public:
  // `code` is machine-readable ("queue_full"); `field` names the offending request field, if any.
  JobError(JobErrorKind kind, std::string code, const std::string& detail, std::string field = "",
           int retry_after_s = 0)
      : std::runtime_error(detail), kind_(kind), code_(std::move(code)), field_(std::move(field)),
        retry_after_s_(retry_after_s) {}

  JobErrorKind kind() const { return kind_; }
  const std::string& code() const { return code_; }
  const std::string& field() const { return field_; }
  // Seconds after which trying again makes sense (queue full, shutting down); 0 for none.
  int retry_after_s() const { return retry_after_s_; }

 private:
  JobErrorKind kind_;
  std::string code_;
  std::string field_;
  int retry_after_s_;
};

}  // namespace gaitsynth::server
