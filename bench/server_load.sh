#!/usr/bin/env bash
# Requests per second of the HTTP service on loopback, measured with wrk (Debian package `wrk`):
# GET /v1/jobs/{id} of a finished job, and GET /v1/jobs/{id}/trajectory once it is cached.
#   bash bench/server_load.sh [gaitsynth-binary] [seconds] [connections]
# Defaults: build/gaitsynth, 10 s, 32 connections; wrk uses 2 threads. The server runs with
# --log-level warn (one JSON log line per request at info costs throughput) and its defaults
# otherwise (16 HTTP threads, keep-alive). On a 2-core machine wrk and the server share the CPUs.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
binary="${1:-$root/build/gaitsynth}"
seconds="${2:-10}"
connections="${3:-32}"
command -v wrk >/dev/null || { echo "server_load: wrk not installed (apt-get install wrk)" >&2; exit 1; }
command -v curl >/dev/null || { echo "server_load: curl not installed" >&2; exit 1; }

work="$(mktemp -d "${TMPDIR:-/tmp}/gaitsynth-bench-XXXXXX")"
"$binary" serve --port 0 --port-file "$work/port" --data "$work/data" --log-level warn --shutdown cancel \
  2>"$work/server.log" &
pid=$!
trap 'kill -TERM $pid 2>/dev/null; wait $pid 2>/dev/null; rm -rf "$work"' EXIT
for _ in $(seq 100); do [ -s "$work/port" ] && break; sleep 0.05; done
port="$(cat "$work/port")"
base="http://127.0.0.1:$port"

# one finished job to read
id="$(curl -sf -X POST "$base/v1/jobs" -H 'Content-Type: application/json' \
      -d '{"speed": 0.3, "solver": {"time_limit_s": 5}}' | sed -n 's/.*"id":"\([0-9a-f]\{32\}\)".*/\1/p')"
[ -n "$id" ] || { echo "server_load: submission failed" >&2; exit 1; }
for _ in $(seq 600); do
  curl -sf "$base/v1/jobs/$id" | grep -q '"status":"succeeded"' && break
  sleep 0.05
done
curl -sf "$base/v1/jobs/$id" | grep -q '"status":"succeeded"' || { echo "server_load: job did not succeed" >&2; exit 1; }
job_bytes="$(curl -sf "$base/v1/jobs/$id" | wc -c)"
traj_bytes="$(curl -sf "$base/v1/jobs/$id/trajectory" | wc -c)"   # computes and caches it

run() {
  local name="$1" url="$2" bytes="$3"
  local out rps latency
  out="$(wrk -t2 -c"$connections" -d"${seconds}s" --latency "$url")"
  rps="$(echo "$out" | awk '/Requests\/sec/ {print $2}')"
  latency="$(echo "$out" | awk '/Latency/ && !/Distribution/ {print $2; exit}')"
  p99="$(echo "$out" | awk '$1 == "99%" {print $2}')"
  errors="$(echo "$out" | awk '/Non-2xx|Socket errors/ {print}' | tr '\n' ' ')"
  printf '%-34s %10s req/s   mean latency %8s   p99 %8s   body %7s B  %s\n' "$name" "$rps" "$latency" "$p99" "$bytes" "$errors"
}

echo "gaitsynth server on $base, wrk -t2 -c$connections -d${seconds}s, $(nproc) CPUs"
run "GET /healthz" "$base/healthz" "-"
run "GET /v1/jobs/{id}" "$base/v1/jobs/$id" "$job_bytes"
run "GET /v1/jobs/{id}/trajectory (cached)" "$base/v1/jobs/$id/trajectory" "$traj_bytes"
