// The one schema of both stores, as an ordered list of versioned migrations. Each store applies,
// at start, every migration newer than the version it finds (SQLite: PRAGMA user_version;
// PostgreSQL: the gaitsynth_schema table, under an advisory lock so that processes starting
// together apply each step once), each in one transaction, and refuses a database whose version
// is newer than this build's. The two dialects of a step describe the same tables and columns.
#pragma once

#include <string_view>
#include <vector>

namespace gaitsynth::server {

struct Migration {
  int version;               // 1, 2, ... without gaps
  std::string_view what;     // one line, for the log
  std::string_view sqlite;   // statements for SQLite (without the user_version bump)
  std::string_view postgres; // the same step for PostgreSQL 15
  // SQLite cannot alter a CHECK constraint: a step that rebuilds a table needs foreign keys off
  // (a PRAGMA that has no effect inside a transaction).
  bool sqlite_rebuilds_tables = false;
};

const std::vector<Migration>& migrations();

}  // namespace gaitsynth::server
