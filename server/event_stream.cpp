#include "server/event_stream.hpp"

#include <algorithm>
#include <chrono>
#include <memory>

#include "server/artifacts.hpp"
#include "server/http_transport.hpp"
#include "server/job_document.hpp"
#include "server/problem.hpp"

#include <httplib.h>  // last: see http_transport.hpp

namespace gaitsynth::server {

using json = nlohmann::json;

void EventStreams::open(const std::string& id, httplib::Response& res) {
  if (streams_.fetch_add(1) >= config_.max_streams) {
    streams_--;
    metrics_.streams_rejected++;
    ApiError e(429, "too_many_streams",
               "too many event streams are open (" + std::to_string(config_.max_streams) + "); poll GET /v1/jobs/" + id +
                   " or retry later");
    e.retry_after_s = 5;
    throw e;
  }
  metrics_.streams_open = streams_.load();
  struct Stream {
    std::string id;
    std::uint64_t seen = 0;
    long event = 0;
    Clock::time_point deadline, last_write;
    bool started = false;
  };
  auto st = std::make_shared<Stream>();
  st->id = id;
  st->deadline =
      Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(config_.stream_timeout_s));
  st->last_write = Clock::now();
  res.set_header("Cache-Control", "no-store");
  res.set_header("X-Accel-Buffering", "no");
  res.set_chunked_content_provider(
      "text/event-stream",
      [this, st](std::size_t, httplib::DataSink& sink) {
        const auto write = [&](const std::string& text) {
          st->last_write = Clock::now();
          return sink.write(text.data(), text.size());
        };
        if (!st->started) {
          st->started = true;
          if (!write("retry: 2000\n\n")) return false;
        }
        if (peer_closed(current_socket())) return false;  // the client left: end the stream, free the thread
        const auto now = Clock::now();
        if (stopping_) {
          const bool ok = write("event: shutdown\ndata: {\"reconnect\":true}\n\n");
          sink.done();
          return ok;
        }
        if (now >= st->deadline) {
          const bool ok = write("event: timeout\ndata: {\"reconnect\":true}\n\n");
          sink.done();
          return ok;
        }
        const auto wait = std::min<Clock::duration>(std::chrono::milliseconds(500), st->deadline - now);
        const JobSnapshot snap =
            jobs_.wait_for_change(st->id, st->seen, std::chrono::duration_cast<std::chrono::milliseconds>(wait));
        if (!snap.job) {
          const bool ok = write("event: end\ndata: {\"id\":\"" + st->id + "\",\"deleted\":true}\n\n");
          sink.done();
          return ok;
        }
        if (snap.version != st->seen) {
          st->seen = snap.version;
          const bool end = is_finished(snap.job->status);
          const std::string data =
              job_document(*snap.job, Artifacts::images_available()).dump(-1, ' ', false, json::error_handler_t::replace);
          if (!write("id: " + std::to_string(++st->event) + "\nevent: " + (end ? "end" : "progress") + "\ndata: " + data +
                     "\n\n"))
            return false;
          if (end) sink.done();
          return true;
        }
        if (Clock::now() - st->last_write >= std::chrono::seconds(15)) return write(": keep-alive\n\n");
        return true;
      },
      [this](bool) {
        streams_--;
        metrics_.streams_open = streams_.load();
      });
}

}  // namespace gaitsynth::server
