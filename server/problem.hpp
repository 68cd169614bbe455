// Errors at the HTTP edge: an `ApiError` carries the status, a machine-readable code, the
// offending field (a path like "robot.links.torso.mass" or a query parameter name) and what is
// wrong; the HTTP layer turns it into an RFC 9457 `application/problem+json` body, in one place.
#pragma once

#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace gaitsynth::server {

inline constexpr const char* kProblemContentType = "application/problem+json";

class ApiError : public std::runtime_error {
 public:
  // `detail` is the human-readable explanation; it should start with the field when there is one.
  ApiError(int status, std::string code, const std::string& detail, std::string field = "")
      : std::runtime_error(detail), status_(status), code_(std::move(code)), detail_(detail), field_(std::move(field)) {}

  int status() const { return status_; }
  // what(), whole even when it holds a NUL (echoed client text), where what() would end.
  const std::string& detail() const { return detail_; }
  const std::string& code() const { return code_; }
  const std::string& field() const { return field_; }

  // Seconds for a `Retry-After` header (429/503); 0 for none.
  int retry_after_s = 0;
  // Further response headers (e.g. `Allow` for 405).
  std::vector<std::pair<std::string, std::string>> headers;

 private:
  int status_;
  std::string code_;
  std::string detail_;
  std::string field_;
};

// The reason phrase of an HTTP status ("Bad Request"), "Error" when unknown.
const char* status_reason(int status);

// `{"type": "about:blank", "title", "status", "detail", "code", "field"?, "instance"?}`.
std::string problem_json(int status, const std::string& code, const std::string& detail, const std::string& field = "",
                         const std::string& instance = "");

// Shorthands for the common cases.
inline ApiError bad_field(const std::string& field, const std::string& what) {
  return ApiError(400, "invalid_field", field.empty() ? what : field + ": " + what, field);
}
inline ApiError not_found(const std::string& what) { return ApiError(404, "not_found", what); }
inline ApiError conflict(const std::string& what) { return ApiError(409, "conflict", what); }

}  // namespace gaitsynth::server
