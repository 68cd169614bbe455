# A private PostgreSQL 15 for one test driver, sourced by the drivers that need one:
#
#   source "$src/tests/scripts/lib/pg_env.sh"
#   pg_start || { echo "SKIPPED: ..."; exit 0; }   # sets PG_URL, PG_PORT, PG_DIR; stopped on exit
#   pg_new_database NAME                           # prints postgresql://... of a fresh database
#   pg_restart                                     # fast stop (clients see their connections drop), start
#
# initdb in a temporary directory, run as an unprivileged user (PostgreSQL refuses to run as root;
# CI runs as root, so the `postgres` account of the Debian package is used through runuser),
# listening on a free loopback port only, trust authentication on loopback, no fsync (a test
# database is thrown away). The server is stopped, and the directory removed, when the driver exits
# for whatever reason (an EXIT trap that chains any trap the driver set before).
#
# Optional, set before pg_start: PG_LISTEN (addresses, default 127.0.0.1), PG_TRUST_NET (a CIDR
# whose clients are trusted besides loopback), PG_NETNS (a network namespace to run the server in).
PG_BIN=${PG_BIN:-/usr/lib/postgresql/15/bin}
PG_URL= PG_PORT= PG_DIR=

pg_as_owner() {
  local prefix=()
  [ -n "${PG_NETNS:-}" ] && prefix=(ip netns exec "$PG_NETNS")
  if [ "$(id -u)" = 0 ]; then "${prefix[@]}" runuser -u postgres -- "$@"; else "${prefix[@]}" "$@"; fi
}

pg_free_port() {
  local port
  for _ in $(seq 1 50); do
    port=$((20000 + RANDOM % 30000))
    if ! (exec 3<>"/dev/tcp/127.0.0.1/$port") 2>/dev/null; then echo "$port"; return 0; fi
  done
  return 1
}

pg_available() {
  [ -x "$PG_BIN/initdb" ] && [ -x "$PG_BIN/pg_ctl" ] || return 1
  if [ "$(id -u)" = 0 ]; then id postgres >/dev/null 2>&1 || return 1; fi
  return 0
}

pg_stop() {
  [ -n "$PG_DIR" ] || return 0
  if [ -f "$PG_DIR/data/postmaster.pid" ]; then
    pg_as_owner "$PG_BIN/pg_ctl" -D "$PG_DIR/data" -m immediate -w -t 30 stop >/dev/null 2>&1 || true
  fi
  rm -rf "$PG_DIR"
  PG_DIR=
}

pg_start() {
  pg_available || { echo "pg_env: PostgreSQL 15 is not installed ($PG_BIN/initdb) or there is no postgres user" >&2; return 1; }
  PG_DIR=$(mktemp -d /tmp/gaitsynth-pg-XXXXXX) || return 1
  chmod 755 "$PG_DIR"
  [ "$(id -u)" = 0 ] && chown postgres: "$PG_DIR"
  local previous
  previous=$(trap -p EXIT | sed -e "s/^trap -- '//" -e "s/' EXIT\$//")
  # shellcheck disable=SC2064
  trap "pg_stop; $previous" EXIT
  if ! pg_as_owner "$PG_BIN/initdb" -D "$PG_DIR/data" -U postgres --auth=trust -E UTF8 --locale=C.UTF-8 \
      >"$PG_DIR/initdb.log" 2>&1; then
    cat "$PG_DIR/initdb.log" >&2
    return 1
  fi
  cat >>"$PG_DIR/data/postgresql.conf" <<CONF
listen_addresses = '${PG_LISTEN:-127.0.0.1}'
unix_socket_directories = '$PG_DIR'
max_connections = 300
shared_buffers = 32MB
fsync = off
synchronous_commit = off
full_page_writes = off
CONF
  [ -n "${PG_TRUST_NET:-}" ] && echo "host all all $PG_TRUST_NET trust" >>"$PG_DIR/data/pg_hba.conf"
  local attempt
  for attempt in 1 2 3; do
    PG_PORT=$(pg_free_port) || return 1
    if pg_as_owner "$PG_BIN/pg_ctl" -D "$PG_DIR/data" -o "-p $PG_PORT" -l "$PG_DIR/server.log" -w -t 60 start \
        >/dev/null 2>&1; then
      PG_URL="postgresql://postgres@127.0.0.1:$PG_PORT/postgres"
      export PG_URL PG_PORT PG_DIR
      return 0
    fi
  done
  tail -20 "$PG_DIR/server.log" >&2
  return 1
}

pg_restart() {
  pg_as_owner "$PG_BIN/pg_ctl" -D "$PG_DIR/data" -m fast -w -t 60 stop >/dev/null
  sleep "${1:-0}"
  pg_as_owner "$PG_BIN/pg_ctl" -D "$PG_DIR/data" -o "-p $PG_PORT" -l "$PG_DIR/server.log" -w -t 60 start >/dev/null
}

pg_psql() {
  pg_as_owner "$PG_BIN/psql" -h "$PG_DIR" -p "$PG_PORT" -U postgres -X -q -t -A -v ON_ERROR_STOP=1 "$@"
}

pg_new_database() {
  pg_psql -d postgres -c "CREATE DATABASE \"$1\"" >/dev/null || return 1
  echo "postgresql://postgres@127.0.0.1:$PG_PORT/$1"
}
