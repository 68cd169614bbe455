// The front-end's files under --web. Served by our own code rather than cpp-httplib's mount
// point: 0.11.4's mount point follows symbolic links and sends no ETag, and it answers errors in
// its own format; here a path is plain segments only (no dot files, no ".."), bodies carry a strong
// ETag, and every miss is a problem document.
#pragma once

#include <string>

// forward declarations: httplib.h is included last, in .cpp files only, because it brings
// <resolv.h> whose `_res` macro breaks Eigen headers included after it
namespace httplib {
struct Request;
struct Response;
}  // namespace httplib

namespace gaitsynth::server {

class StaticFiles {
 public:
  explicit StaticFiles(std::string web_dir) : web_dir_(std::move(web_dir)) {}

  // Answers GET `req.path` from the web directory. With `index` (the route "/"), a page saying
  // what runs here when no front-end is installed; else throws ApiError 404 for a miss.
  void serve(const httplib::Request& req, httplib::Response& res, bool index) const;

 private:
  std::string web_dir_;
};

}  // namespace gaitsynth::server
