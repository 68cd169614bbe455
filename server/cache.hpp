// An in-memory, byte-bounded LRU of computed response bodies (trajectories, images, finished job
// documents), with one computation per key at a time: concurrent requests for the same missing
// artefact wait for the first one's result instead of computing it again.
#pragma once

#include <cstddef>
#include <functional>
#include <future>
#include <list>
#include <map>
#include <memory>
#include <mutex>
#include <string>

#include "server/metrics.hpp"

namespace gaitsynth::server {

struct CachedBody {
  std::string body;
  std::string content_type;
  std::string etag;  // strong, quoted
  // An object the entry keeps instead of (or besides) a text: the compact samples a streamed
  // trajectory is written from, shared by every response that sends it. Counted in the cache's
  // bytes as `held_bytes`.
  std::shared_ptr<const void> held{};
  std::size_t held_bytes = 0;
};

// A body too large to hold in memory or cache (a long trajectory): its text is made a piece at a
// time while it is sent. The ETag is derived from what the body is computed from (the stored
// result's ETag and the query), so a revalidation costs nothing.
struct StreamedBody {
  std::string content_type;
  std::string etag;  // strong, quoted
  // Appends the next piece to `piece`; false once the body is complete. Called on the sending
  // thread, one call after another.
  std::function<bool(std::string& piece)> next_piece;
};

// What an artefact route answers: a whole body (cached) or a streamed one.
struct ArtifactBody {
  ArtifactBody() = default;
  ArtifactBody(std::shared_ptr<const CachedBody> body) : whole(std::move(body)) {}  // NOLINT: implicit on purpose
  ArtifactBody(std::shared_ptr<StreamedBody> body) : streamed(std::move(body)) {}   // NOLINT: implicit on purpose
  std::shared_ptr<const CachedBody> whole;
  std::shared_ptr<StreamedBody> streamed;
};

class ArtifactCache {
 public:
  ArtifactCache(std::size_t max_bytes, Metrics& metrics) : max_bytes_(max_bytes), metrics_(metrics) {}

  std::shared_ptr<const CachedBody> get(const std::string& key);
  void put(const std::string& key, std::shared_ptr<const CachedBody> value);
  // Cached value, or `compute()` run once for every concurrent caller; exceptions reach them all.
  std::shared_ptr<const CachedBody> get_or_compute(const std::string& key,
                                                   const std::function<CachedBody()>& compute);
  // Drops every key starting with `prefix` (a deleted job's artefacts: "<id>/").
  void erase_prefix(const std::string& prefix);

  std::size_t bytes() const;
  std::size_t entries() const;

 private:
  struct Entry {
    std::shared_ptr<const CachedBody> value;
    std::list<std::string>::iterator lru;
  };
  void insert_locked(const std::string& key, std::shared_ptr<const CachedBody> value);
  static std::size_t cost(const std::string& key, const CachedBody& v) {
    return key.size() + v.body.size() + v.held_bytes + v.content_type.size() + v.etag.size() + 64;
  }

  const std::size_t max_bytes_;
  Metrics& metrics_;
  mutable std::mutex mutex_;
  std::map<std::string, Entry> entries_;
  std::list<std::string> lru_;  // most recent first
  std::size_t bytes_ = 0;
  std::map<std::string, std::shared_future<std::shared_ptr<const CachedBody>>> in_flight_;
};

}  // namespace gaitsynth::server
