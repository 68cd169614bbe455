#include "server/cache.hpp"

namespace gaitsynth::server {

std::shared_ptr<const CachedBody> ArtifactCache::get(const std::string& key) {
  std::lock_guard lock(mutex_);
  const auto it = entries_.find(key);
  if (it == entries_.end()) return nullptr;
  lru_.splice(lru_.begin(), lru_, it->second.lru);
  return it->second.value;
}

void ArtifactCache::put(const std::string& key, std::shared_ptr<const CachedBody> value) {
  std::lock_guard lock(mutex_);
  insert_locked(key, std::move(value));
}

void ArtifactCache::insert_locked(const std::string& key, std::shared_ptr<const CachedBody> value) {
  const std::size_t c = cost(key, *value);
  if (c > max_bytes_ / 4) return;  // one artefact never takes more than a quarter of the cache
  if (const auto it = entries_.find(key); it != entries_.end()) {
    bytes_ -= cost(key, *it->second.value);
    lru_.erase(it->second.lru);
    entries_.erase(it);
  }
  while (bytes_ + c > max_bytes_ && !lru_.empty()) {
    const auto victim = entries_.find(lru_.back());
    bytes_ -= cost(victim->first, *victim->second.value);
    entries_.erase(victim);
    lru_.pop_back();
  }
  lru_.push_front(key);
  entries_[key] = Entry{std::move(value), lru_.begin()};
  bytes_ += c;
}

std::shared_ptr<const CachedBody> ArtifactCache::get_or_compute(const std::string& key,
                                                                const std::function<CachedBody()>& compute) {
  std::promise<std::shared_ptr<const CachedBody>> promise;
  {
    std::unique_lock lock(mutex_);
    if (const auto it = entries_.find(key); it != entries_.end()) {
      lru_.splice(lru_.begin(), lru_, it->second.lru);
      metrics_.cache_hits++;
      return it->second.value;
    }
    if (const auto it = in_flight_.find(key); it != in_flight_.end()) {
      auto future = it->second;
      lock.unlock();
      metrics_.cache_hits++;
      return future.get();
    }
    in_flight_.emplace(key, promise.get_future().share());
  }
  metrics_.cache_misses++;
  try {
    auto value = std::make_shared<const CachedBody>(compute());
    std::lock_guard lock(mutex_);
    insert_locked(key, value);
    in_flight_.erase(key);
    promise.set_value(value);
    return value;
  } catch (...) {
    std::lock_guard lock(mutex_);
    in_flight_.erase(key);
    promise.set_exception(std::current_exception());
    throw;
  }
}

void ArtifactCache::erase_prefix(const std::string& prefix) {
  std::lock_guard lock(mutex_);
  for (auto it = entries_.lower_bound(prefix); it != entries_.end() && it->first.rfind(prefix, 0) == 0;) {
    bytes_ -= cost(it->first, *it->second.value);
    lru_.erase(it->second.lru);
    it = entries_.erase(it);
  }
}

std::size_t ArtifactCache::bytes() const {
  std::lock_guard lock(mutex_);
  return bytes_;
}

std::size_t ArtifactCache::entries() const {
  std::lock_guard lock(mutex_);
  return entries_.size();
}

}  // namespace gaitsynth::server
