#include "server/http_util.hpp"

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <ctime>

namespace gaitsynth::server {

namespace {

std::uint64_t fnv1a(std::string_view bytes, std::uint64_t basis) {
  std::uint64_t h = basis;
  for (unsigned char c : bytes) {
    h ^= c;
    h *= 0x100000001b3ULL;
  }
  return h;
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

std::string_view opaque(std::string_view tag) {
  tag = trim(tag);
  if (tag.size() >= 2 && tag[0] == 'W' && tag[1] == '/') tag.remove_prefix(2);
  return tag;
}

}  // namespace

std::string strong_etag(std::string_view bytes) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "\"%016llx%016llx-%zx\"",
                static_cast<unsigned long long>(fnv1a(bytes, 0xcbf29ce484222325ULL)),
                static_cast<unsigned long long>(fnv1a(bytes, 0x84222325cbf29ce4ULL)), bytes.size());
  return buf;
}

bool if_none_match(std::string_view header, std::string_view etag) {
  header = trim(header);
  if (header == "*") return true;
  const std::string_view want = opaque(etag);
  while (!header.empty()) {
    const auto comma = header.find(',');
    const std::string_view item = header.substr(0, comma);
    if (opaque(item) == want) return true;
    if (comma == std::string_view::npos) break;
    header.remove_prefix(comma + 1);
  }
  return false;
}

std::string rfc3339(TimestampMs ms) {
  if (ms <= 0) return "";
  const std::time_t secs = static_cast<std::time_t>(ms / 1000);
  std::tm tm{};
  gmtime_r(&secs, &tm);
  // strftime, not snprintf of the int fields: the compiler cannot bound those ints (a year may
  // have 11 digits to it) and rightly warns that a fixed buffer may truncate.
  char buf[64];
  const std::size_t n = std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  const int milli = static_cast<int>(ms % 1000);
  std::string out(buf, n);
  out += '.';
  out += static_cast<char>('0' + milli / 100);
  out += static_cast<char>('0' + milli / 10 % 10);
  out += static_cast<char>('0' + milli % 10);
  out += 'Z';
  return out;
}

TimestampMs now_ms() {
  using namespace std::chrono;
  return duration_cast<milliseconds>(system_clock::now().time_since_epoch()).count();
}

}  // namespace gaitsynth::server
