// What both stores share: choosing one from the command line, and lease tokens.
#include <cstdio>
#include <random>

#include "server/storage.hpp"

namespace gaitsynth::server {

std::string random_token() {
  thread_local std::mt19937_64 rng([] {
    std::random_device device;
    std::seed_seq seq{device(), device(), device(), device()};
    return std::mt19937_64(seq);
  }());
  char buf[40];
  std::snprintf(buf, sizeof buf, "%016llx%016llx", static_cast<unsigned long long>(rng()),
                static_cast<unsigned long long>(rng()));
  return buf;
}

std::unique_ptr<Storage> open_storage(const std::string& store_url, const std::string& data_dir) {
  if (store_url.empty()) return open_sqlite_storage(data_dir);
  return open_postgres_storage(store_url);
}

}  // namespace gaitsynth::server
