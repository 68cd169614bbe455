#!/usr/bin/env bash
# Study throughput with 1 and 2 `gaitsynth worker` processes (one optimization thread each) on a
# private PostgreSQL 15 (tests/scripts/lib/pg_env.sh): the same study of CELLS cells (torso mass ×
# femur length × speed near RABBIT) submitted to a `serve --workers 0` front end, timed from the
# POST to the study's end, REPEAT times per worker count. Prints cells/s and the speed-up.
#   bash bench/study_throughput.sh build/gaitsynth [CELLS=40] [REPEAT=2]
# A wall-clock measurement: run it on an otherwise idle machine (docs/scale-out.md quotes it).
set -uo pipefail
binary=$(realpath "$1") cells_wanted=${2:-40} repeat=${3:-2}
src=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
source "$src/tests/scripts/lib/pg_env.sh"
command -v jq >/dev/null || { echo "jq is needed"; exit 2; }
pg_start || { echo "could not start PostgreSQL 15"; exit 1; }
work=$(mktemp -d /tmp/gaitsynth-study-bench-XXXXXX)
pids=()
cleanup() { for p in "${pids[@]}"; do kill -KILL "$p" 2>/dev/null; done; wait 2>/dev/null; rm -rf "$work"; }
trap 'cleanup; pg_stop' EXIT

# the grid: masses × 4 femur lengths × 2 speeds, masses as many as make CELLS
masses=$(( (cells_wanted + 7) / 8 ))
study=$(jq -n --argjson m "$masses" '{
  base: {solver: {max_iterations: 40, ss_intervals: 10, ds_intervals: 6, verify_ss_intervals: 24, verify_ds_intervals: 16}},
  axes: [{field: "robot.links.torso.mass", from: 10, to: 14, steps: $m},
         {field: "robot.links.femur.length", values: [0.38, 0.39, 0.40, 0.41]}],
  speeds: [0.25, 0.3]}')

run() {  # workers -> seconds
  local n=$1 db url api t0 t1 id
  db="bench_${n}_$RANDOM"
  url=$(pg_new_database "$db")
  "$binary" serve --store "$url" --workers 0 --port 0 --port-file "$work/$db.port" --log-level warn 2>>"$work/api.log" &
  pids+=($!)
  for _ in $(seq 1 100); do [ -s "$work/$db.port" ] && break; sleep 0.1; done
  api="http://127.0.0.1:$(cat "$work/$db.port")"
  for w in $(seq 1 "$n"); do
    "$binary" worker --store "$url" --threads 1 --poll 0.2 --log-level warn 2>>"$work/workers.log" &
    pids+=($!)
  done
  sleep 1  # the workers connect and listen
  t0=$(date +%s.%N)
  id=$(curl -sf -XPOST "$api/v1/studies" -H 'Content-Type: application/json' -d "$study" | jq -r .id)
  while [ "$(curl -sf "$api/v1/studies/$id" | jq -r .status)" != succeeded ]; do sleep 0.05; done
  t1=$(date +%s.%N)
  cells=$(curl -sf "$api/v1/studies/$id" | jq .cells)
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null; done
  wait 2>/dev/null
  pids=()
  echo "$cells $(awk -v a="$t0" -v b="$t1" 'BEGIN { print b - a }')"
}

echo "load average before: $(cut -d' ' -f1-3 /proc/loadavg); $(nproc) cores"
declare -A best=()
for n in 1 2; do
  for r in $(seq 1 "$repeat"); do
    read -r cells secs < <(run "$n")
    printf 'workers %d  run %d  %d cells  %.2f s  %.2f cells/s\n' "$n" "$r" "$cells" "$secs" "$(awk -v c="$cells" -v s="$secs" 'BEGIN { print c / s }')"
    if [ -z "${best[$n]:-}" ] || awk -v a="$secs" -v b="${best[$n]}" 'BEGIN { exit !(a < b) }'; then best[$n]=$secs; fi
  done
done
printf 'best: 1 worker %.2f s, 2 workers %.2f s, speed-up %.2f\n' "${best[1]}" "${best[2]}" "$(awk -v a="${best[1]}" -v b="${best[2]}" 'BEGIN { print a / b }')"
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
