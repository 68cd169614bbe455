#include "server/static_files.hpp"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "server/http_reply.hpp"
#include "server/http_util.hpp"

#include <httplib.h>  // last: see http_transport.hpp

namespace gaitsynth::server {

namespace {

const char* static_content_type(const std::string& path) {
  const auto dot = path.rfind('.');
  const std::string ext = dot == std::string::npos ? "" : lowercase(path.substr(dot + 1));
  if (ext == "html" || ext == "htm") return "text/html; charset=utf-8";
  if (ext == "js" || ext == "mjs") return "text/javascript; charset=utf-8";
  if (ext == "css") return "text/css; charset=utf-8";
  if (ext == "json" || ext == "map") return "application/json";
  if (ext == "webmanifest") return "application/manifest+json";
  if (ext == "svg") return "image/svg+xml";
  if (ext == "png") return "image/png";
  if (ext == "jpg" || ext == "jpeg") return "image/jpeg";
  if (ext == "gif") return "image/gif";
  if (ext == "ico") return "image/x-icon";
  if (ext == "woff2") return "font/woff2";
  if (ext == "wasm") return "application/wasm";
  if (ext == "txt") return "text/plain; charset=utf-8";
  return "application/octet-stream";
}

constexpr const char* kPlaceholderIndex = R"(<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>gaitsynth</title></head>
<body><h1>gaitsynth</h1>
<p>The web front-end is not installed (no web/index.html). The HTTP API is running:
<a href="/openapi.json">/openapi.json</a> describes it, <a href="/healthz">/healthz</a> reports its health.</p>
</body></html>
)";

}  // namespace

void StaticFiles::serve(const httplib::Request& req, httplib::Response& res, bool index) const {
  const std::string& path = req.path;
  std::string rel = path.size() > 1 ? path.substr(1) : "";
  if (rel.empty() || rel.back() == '/') rel += "index.html";
  // No way out of the web directory: plain segments only, no dot files, no "..".
  bool safe = path.size() < 1024 && !rel.empty();
  std::size_t start = 0;
  while (safe && start < rel.size()) {
    const std::size_t slash = std::min(rel.find('/', start), rel.size());
    const std::string seg = rel.substr(start, slash - start);
    safe = !seg.empty() && seg[0] != '.' &&
           std::all_of(seg.begin(), seg.end(), [](char c) {
             return std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '-' || c == '_' || c == '~';
           });
    start = slash + 1;
  }
  const std::filesystem::path root = web_dir_;
  std::filesystem::path file = root / rel;
  std::error_code ec;
  if (safe && std::filesystem::is_directory(file, ec)) file /= "index.html";
  if (!safe || web_dir_.empty() || !std::filesystem::is_regular_file(file, ec)) {
    if (index) {  // no front-end installed: say what runs here
      res.set_header("Cache-Control", "no-cache");
      res.set_content(kPlaceholderIndex, "text/html; charset=utf-8");
      return;
    }
    throw not_found("there is nothing at " + printable_path(path));
  }
  const auto size = std::filesystem::file_size(file, ec);
  if (ec || size > (32u << 20)) throw not_found("there is nothing at " + printable_path(path));
  std::ifstream in(file, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  CachedBody b;
  b.etag = strong_etag(bytes);
  b.body = std::move(bytes);
  b.content_type = static_content_type(file.string());
  send_body(req, res, std::make_shared<const CachedBody>(std::move(b)), "no-cache");
}

}  // namespace gaitsynth::server
