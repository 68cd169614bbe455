#include "server/migrations.hpp"

#include "server/storage.hpp"

namespace gaitsynth::server {

namespace {

constexpr std::string_view kV1Sqlite = R"sql(
CREATE TABLE jobs (
  seq INTEGER PRIMARY KEY AUTOINCREMENT,
  id TEXT NOT NULL UNIQUE,
  kind TEXT NOT NULL CHECK (kind IN ('optimize', 'sweep')),
  status TEXT NOT NULL CHECK (status IN ('queued', 'running', 'succeeded', 'failed', 'cancelled')),
  request TEXT NOT NULL,
  warm_start_parameters TEXT,
  created_at INTEGER NOT NULL,
  started_at INTEGER,
  finished_at INTEGER,
  attempts INTEGER NOT NULL DEFAULT 0,
  progress TEXT,
  summary TEXT,
  error TEXT,
  cancel_requested INTEGER NOT NULL DEFAULT 0
);
CREATE INDEX jobs_by_status ON jobs (status, seq);
CREATE TABLE results (
  job_id TEXT PRIMARY KEY REFERENCES jobs (id) ON DELETE CASCADE,
  document TEXT NOT NULL,
  etag TEXT NOT NULL
);
)sql";

constexpr std::string_view kV1Postgres = R"sql(
CREATE TABLE jobs (
  seq BIGSERIAL PRIMARY KEY,
  id TEXT NOT NULL UNIQUE,
  kind TEXT NOT NULL CONSTRAINT jobs_kind_check CHECK (kind IN ('optimize', 'sweep')),
  status TEXT NOT NULL CHECK (status IN ('queued', 'running', 'succeeded', 'failed', 'cancelled')),
  request TEXT NOT NULL,
  warm_start_parameters TEXT,
  created_at BIGINT NOT NULL,
  started_at BIGINT,
  finished_at BIGINT,
  attempts INTEGER NOT NULL DEFAULT 0,
  progress TEXT,
  summary TEXT,
  error TEXT,
  cancel_requested INTEGER NOT NULL DEFAULT 0
);
CREATE INDEX jobs_by_status ON jobs (status, seq);
CREATE TABLE results (
  job_id TEXT PRIMARY KEY REFERENCES jobs (id) ON DELETE CASCADE,
  document TEXT NOT NULL,
  etag TEXT NOT NULL
);
)sql";

// The queue: a lease (token, expiry on the store's clock, holder) on running jobs, and a kind for
// the cells of a study. The partial indexes keep the claim and the expiry scan on small indexes
// however many finished jobs the table holds.
constexpr std::string_view kV2Sqlite = R"sql(
CREATE TABLE jobs_v2 (
  seq INTEGER PRIMARY KEY AUTOINCREMENT,
  id TEXT NOT NULL UNIQUE,
  kind TEXT NOT NULL CHECK (kind IN ('optimize', 'sweep', 'study_cell')),
  status TEXT NOT NULL CHECK (status IN ('queued', 'running', 'succeeded', 'failed', 'cancelled')),
  request TEXT NOT NULL,
  warm_start_parameters TEXT,
  created_at INTEGER NOT NULL,
  started_at INTEGER,
  finished_at INTEGER,
  attempts INTEGER NOT NULL DEFAULT 0,
  progress TEXT,
  summary TEXT,
  error TEXT,
  cancel_requested INTEGER NOT NULL DEFAULT 0,
  lease_token TEXT,
  lease_expires_at INTEGER,
  worker TEXT
);
INSERT INTO jobs_v2 (seq, id, kind, status, request, warm_start_parameters, created_at, started_at, finished_at,
                     attempts, progress, summary, error, cancel_requested)
  SELECT seq, id, kind, status, request, warm_start_parameters, created_at, started_at, finished_at, attempts,
         progress, summary, error, cancel_requested FROM jobs;
DROP TABLE jobs;
ALTER TABLE jobs_v2 RENAME TO jobs;
CREATE INDEX jobs_by_status ON jobs (status, seq);
CREATE INDEX jobs_queued ON jobs (seq) WHERE status = 'queued';
CREATE INDEX jobs_leases ON jobs (lease_expires_at) WHERE status = 'running';
)sql";

constexpr std::string_view kV2Postgres = R"sql(
ALTER TABLE jobs DROP CONSTRAINT jobs_kind_check;
ALTER TABLE jobs ADD CONSTRAINT jobs_kind_check CHECK (kind IN ('optimize', 'sweep', 'study_cell'));
ALTER TABLE jobs ADD COLUMN lease_token TEXT, ADD COLUMN lease_expires_at BIGINT, ADD COLUMN worker TEXT;
CREATE INDEX jobs_queued ON jobs (seq) WHERE status = 'queued';
CREATE INDEX jobs_leases ON jobs (lease_expires_at) WHERE status = 'running';
)sql";

// Simulation jobs (a closed-loop MuJoCo run of another job's gait, docs/api.md §4): one more kind.
constexpr std::string_view kV3Sqlite = R"sql(
CREATE TABLE jobs_v3 (
  seq INTEGER PRIMARY KEY AUTOINCREMENT,
  id TEXT NOT NULL UNIQUE,
  kind TEXT NOT NULL CHECK (kind IN ('optimize', 'sweep', 'study_cell', 'simulation')),
  status TEXT NOT NULL CHECK (status IN ('queued', 'running', 'succeeded', 'failed', 'cancelled')),
  request TEXT NOT NULL,
  warm_start_parameters TEXT,
  created_at INTEGER NOT NULL,
  started_at INTEGER,
  finished_at INTEGER,
  attempts INTEGER NOT NULL DEFAULT 0,
  progress TEXT,
  summary TEXT,
  error TEXT,
  cancel_requested INTEGER NOT NULL DEFAULT 0,
  lease_token TEXT,
  lease_expires_at INTEGER,
  worker TEXT
);
INSERT INTO jobs_v3 SELECT seq, id, kind, status, request, warm_start_parameters, created_at, started_at, finished_at,
                           attempts, progress, summary, error, cancel_requested, lease_token, lease_expires_at, worker
  FROM jobs;
DROP TABLE jobs;
ALTER TABLE jobs_v3 RENAME TO jobs;
CREATE INDEX jobs_by_status ON jobs (status, seq);
CREATE INDEX jobs_queued ON jobs (seq) WHERE status = 'queued';
CREATE INDEX jobs_leases ON jobs (lease_expires_at) WHERE status = 'running';
)sql";

constexpr std::string_view kV3Postgres = R"sql(
ALTER TABLE jobs DROP CONSTRAINT jobs_kind_check;
ALTER TABLE jobs ADD CONSTRAINT jobs_kind_check CHECK (kind IN ('optimize', 'sweep', 'study_cell', 'simulation'));
)sql";

// Studies (server/studies.cpp): one row per study, and the link of each cell job to its study
// and its place in the grid. Deleting a study deletes its links; the cells are jobs and go with
// their own deletion.
constexpr std::string_view kV4Sqlite = R"sql(
CREATE TABLE studies (
  seq INTEGER PRIMARY KEY AUTOINCREMENT,
  id TEXT NOT NULL UNIQUE,
  spec TEXT NOT NULL,
  cells INTEGER NOT NULL,
  created_at INTEGER NOT NULL,
  cancel_requested INTEGER NOT NULL DEFAULT 0
);
CREATE TABLE study_cells (
  job_id TEXT PRIMARY KEY REFERENCES jobs (id) ON DELETE CASCADE,
  study_id TEXT NOT NULL REFERENCES studies (id) ON DELETE CASCADE,
  cell_index INTEGER NOT NULL,
  UNIQUE (study_id, cell_index)
);
)sql";

constexpr std::string_view kV4Postgres = R"sql(
CREATE TABLE studies (
  seq BIGSERIAL PRIMARY KEY,
  id TEXT NOT NULL UNIQUE,
  spec TEXT NOT NULL,
  cells INTEGER NOT NULL,
  created_at BIGINT NOT NULL,
  cancel_requested INTEGER NOT NULL DEFAULT 0
);
CREATE TABLE study_cells (
  job_id TEXT PRIMARY KEY REFERENCES jobs (id) ON DELETE CASCADE,
  study_id TEXT NOT NULL REFERENCES studies (id) ON DELETE CASCADE,
  cell_index INTEGER NOT NULL,
  UNIQUE (study_id, cell_index)
);
)sql";

// The claim takes a waiting single job before any study cell (docs/scale-out.md §2): one partial
// index for each, so that neither lookup scans the other's rows (20 000 queued cells made one
// claim ordered by kind 2.3 ms on SQLite, 2 µs by index).
constexpr std::string_view kV5 = R"sql(
CREATE INDEX jobs_queued_single ON jobs (seq) WHERE status = 'queued' AND kind <> 'study_cell';
CREATE INDEX jobs_queued_cells ON jobs (seq) WHERE status = 'queued' AND kind = 'study_cell';
)sql";

}  // namespace

const std::vector<Migration>& migrations() {
  static const std::vector<Migration> list = {
      {1, "jobs and results", kV1Sqlite, kV1Postgres, false},
      {2, "leases for the shared queue; study_cell jobs", kV2Sqlite, kV2Postgres, true},
      {3, "simulation jobs", kV3Sqlite, kV3Postgres, true},
      {4, "studies and the link of their cells", kV4Sqlite, kV4Postgres, false},
      {5, "single jobs claimed before study cells", kV5, kV5, false},
  };
  static_assert(kSchemaVersion == 5, "kSchemaVersion is the last migration's version");
  return list;
}

}  // namespace gaitsynth::server
