#!/usr/bin/env bash
# Wall time of a sweep job (0.1:0.8:0.05 m/s, exact friction, defaults otherwise) on the server
# with one worker and with two: the job's started_at to finished_at, as the server stores them.
#   bash bench/sweep_job.sh [gaitsynth-binary] [rounds]
# Each round starts a server with --workers 1, then one with --workers 2 (interleaved, so that a
# slow spell of a shared machine falls on both), submits a warm-up sweep and then three measured
# ones, one at a time. Prints every job's time, the medians and their ratio.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
binary="${1:-$root/build/gaitsynth}"
rounds="${2:-3}"
command -v curl >/dev/null || { echo "sweep_job: curl not installed" >&2; exit 1; }

work="$(mktemp -d "${TMPDIR:-/tmp}/gaitsynth-bench-XXXXXX")"
pid=""
trap '[ -n "$pid" ] && kill -TERM $pid 2>/dev/null; wait 2>/dev/null; rm -rf "$work"' EXIT
speeds='[0.1,0.15,0.2,0.25,0.3,0.35,0.4,0.45,0.5,0.55,0.6,0.65,0.7,0.75,0.8]'

field() { sed -n "s/.*\"$1\":\"\\([^\"]*\\)\".*/\\1/p"; }
seconds() { date -u -d "$1" +%s.%N; }

# one sweep job on the server at $1, to its end; prints its started_at → finished_at in seconds
sweep_once() {
  local base="$1" id doc status
  id="$(curl -sf -X POST "$base/v1/sweeps" -H 'Content-Type: application/json' -d "{\"speeds\": $speeds}" | field id)"
  [ -n "$id" ] || { echo "sweep_job: submission failed" >&2; exit 1; }
  # the job's event stream ends with the job: one idle client instead of a polling loop, whose
  # processes would take CPU from the two chains on a 2-core machine
  curl -sfN --max-time 120 "$base/v1/jobs/$id/events" >/dev/null || true
  doc="$(curl -sf "$base/v1/jobs/$id")"
  status="$(printf '%s' "$doc" | field status)"
  [ "$status" = succeeded ] || { echo "sweep_job: job $id ended $status" >&2; exit 1; }
  awk -v a="$(seconds "$(printf '%s' "$doc" | field started_at)")" \
      -v b="$(seconds "$(printf '%s' "$doc" | field finished_at)")" 'BEGIN { printf "%.3f\n", b - a }'
}

declare -A times=([1]="" [2]="")
for round in $(seq "$rounds"); do
  for workers in 1 2; do
    rm -rf "$work/data" "$work/port"
    "$binary" serve --port 0 --port-file "$work/port" --data "$work/data" --workers "$workers" \
      --log-level warn --shutdown cancel 2>"$work/server.log" &
    pid=$!
    for _ in $(seq 100); do [ -s "$work/port" ] && break; sleep 0.05; done
    base="http://127.0.0.1:$(cat "$work/port")"
    sweep_once "$base" >/dev/null  # warm-up: first use of the quadrature rules, the database
    for _ in 1 2 3; do
      t="$(sweep_once "$base")"
      times[$workers]+="$t "
      echo "round $round, --workers $workers: $t s"
    done
    kill -TERM $pid; wait $pid 2>/dev/null || true
    pid=""
  done
done

median() { tr ' ' '\n' | sed '/^$/d' | sort -g | awk '{ v[NR] = $1 } END { print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }
one="$(printf '%s' "${times[1]}" | median)"
two="$(printf '%s' "${times[2]}" | median)"
awk -v a="$one" -v b="$two" 'BEGIN { printf "median: --workers 1 %.3f s, --workers 2 %.3f s, ratio %.2f\n", a, b, b / a }'
