#include "server/problem.hpp"

#include <nlohmann/json.hpp>

namespace gaitsynth::server {

const char* status_reason(int status) {
  switch (status) {
    case 200: return "OK";
    case 202: return "Accepted";
    case 204: return "No Content";
    case 304: return "Not Modified";
    case 400: return "Bad Request";
    case 401: return "Unauthorized";
    case 404: return "Not Found";
    case 405: return "Method Not Allowed";
    case 408: return "Request Timeout";
    case 409: return "Conflict";
    case 411: return "Length Required";
    case 413: return "Content Too Large";
    case 414: return "URI Too Long";
    case 415: return "Unsupported Media Type";
    case 416: return "Range Not Satisfiable";
    case 417: return "Expectation Failed";
    case 422: return "Unprocessable Content";
    case 429: return "Too Many Requests";
    case 431: return "Request Header Fields Too Large";
    case 500: return "Internal Server Error";
    case 501: return "Not Implemented";
    case 503: return "Service Unavailable";
    default: return "Error";
  }
}

std::string problem_json(int status, const std::string& code, const std::string& detail, const std::string& field,
                         const std::string& instance) {
  nlohmann::json doc = {{"type", "about:blank"},
                        {"title", status_reason(status)},
                        {"status", status},
                        {"detail", detail},
                        {"code", code}};
  if (!field.empty()) doc["field"] = field;
  if (!instance.empty()) doc["instance"] = instance;
  // Request text may be echoed in `detail`; never fail on invalid UTF-8 from a client.
  return doc.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

}  // namespace gaitsynth::server
