#!/usr/bin/env bash
# Simulation jobs on a shared store (docs/api.md §8, docs/scale-out.md), on a real PostgreSQL 15
# started here (tests/scripts/lib/pg_env.sh): a `serve --workers 0` API process and one
# `gaitsynth worker` process. The optimization and its closed-loop simulation both run on the
# remote worker; the simulation's result is the same walk as `gaitsynth simulate` on the same gait
# (half steps, physics steps and speed alike); its progress reaches the API through the store; a
# cancel reaches a running simulation on the worker; its GIF and plots are served by the API.
# Registered with CTest: bash tests/scripts/pg_simulation.sh <gaitsynth-binary> <source-dir>
set -uo pipefail
binary=$1 src=$2
for tool in curl jq; do
  command -v $tool >/dev/null || { echo "SKIPPED: $tool is not installed (scripts/install-deps.sh installs it)"; exit 0; }
done
source "$src/tests/scripts/lib/pg_env.sh"
pg_available || { echo "SKIPPED: PostgreSQL 15 is not installed (scripts/install-deps.sh installs postgresql-15)"; exit 0; }

work=$(mktemp -d /tmp/gaitsynth-pgsim-XXXXXX)
api_pid="" worker_pid=""
failures=0
cleanup() {  # pg_env's EXIT trap stops PostgreSQL, then calls this
  for p in $api_pid $worker_pid; do kill -KILL "$p" 2>/dev/null; done
  wait 2>/dev/null
  if ((failures)); then for f in "$work"/*.log; do echo "--- $f"; tail -15 "$f"; done; fi
  rm -rf "$work"
}
trap cleanup EXIT
pass() { printf 'ok    %s\n' "$*"; }
fail() { printf 'FAIL  %s\n' "$*"; failures=$((failures + 1)); }

pg_start || { echo "FAIL: could not start PostgreSQL"; exit 1; }
url=$(pg_new_database simulation) || { echo "FAIL: createdb"; exit 1; }

"$binary" serve --port 0 --port-file "$work/api.port" --log-level warn --store "$url" --workers 0 --lease 2 \
  2>"$work/api.log" &
api_pid=$!
for _ in $(seq 1 300); do [ -s "$work/api.port" ] && break; sleep 0.1; done
[ -s "$work/api.port" ] || { fail "the API process did not start"; exit 1; }
api="http://127.0.0.1:$(cat "$work/api.port")"
"$binary" worker --store "$url" --lease 2 --poll 0.5 --name remote --log-level info 2>"$work/worker.log" &
worker_pid=$!

wait_status() {  # id seconds statuses-regex -> the job document
  local end=$((SECONDS + $2)) doc
  while ((SECONDS < end)); do
    doc=$(curl -sf "$api/v1/jobs/$1")
    [[ $(jq -r .status <<<"$doc") =~ $3 ]] && { echo "$doc"; return 0; }
    sleep 0.1
  done
  echo "$doc"
  return 1
}
worker_of() { pg_psql -d simulation -c "SELECT worker FROM jobs WHERE id = '$1'" 2>/dev/null; }

gait=$(curl -sf -XPOST "$api/v1/jobs" -H 'Content-Type: application/json' \
  -d '{"speed": 0.3, "solver": {"time_limit_s": 60}}' | jq -r .id)
[[ $gait =~ ^[0-9a-f]{32}$ ]] || { fail "optimize job not accepted: $gait"; exit 1; }
wait_status "$gait" 120 '^(succeeded|failed|cancelled)$' >/dev/null && pass "optimization $gait succeeded on $(worker_of "$gait")" ||
  { fail "optimization did not finish"; exit 1; }

sim=$(curl -sf -XPOST "$api/v1/jobs/$gait/simulations" -H 'Content-Type: application/json' -d '{"half_steps": 10}' | jq -r .id)
[[ $sim =~ ^[0-9a-f]{32}$ ]] || { fail "simulation not accepted: $sim"; exit 1; }
doc=$(wait_status "$sim" 120 '^(succeeded|failed|cancelled)$')
if [ "$(jq -r .status <<<"$doc")" = succeeded ] && [ "$(worker_of "$sim")" = remote ]; then
  pass "simulation $sim succeeded on the remote worker: $(jq -r .result_summary.verdict <<<"$doc")"
else
  fail "simulation: $(jq -c '{status, error}' <<<"$doc"), worker $(worker_of "$sim")"
fi
[ "$(jq -r .kind <<<"$doc")" = simulation ] && [ "$(jq -r .result_summary.half_steps_completed <<<"$doc")" = 10 ] &&
  pass "kind simulation, 10 half steps completed" || fail "summary $(jq -c .result_summary <<<"$doc")"

# the same walk as the CLI on the same gait, settings and physics
curl -sf "$api/v1/jobs/$gait/result" >"$work/gait.json"
curl -sf "$api/v1/jobs/$sim/result" >"$work/sim.json"
"$binary" simulate --result "$work/gait.json" --half-steps 10 --out "$work/cli.json" >/dev/null
same=$(jq -n --slurpfile a "$work/sim.json" --slurpfile b "$work/cli.json" \
  '($a[0].half_steps_completed == $b[0].half_steps_completed) and ($a[0].physics_steps == $b[0].physics_steps) and
   ((($a[0].speed.measured - $b[0].speed.measured) | fabs) < 1e-9 * $b[0].speed.measured) and ($a[0].walked == $b[0].walked)')
[ "$same" = true ] && pass "the remote worker's walk is the CLI's ($(jq -r .physics_steps "$work/sim.json") physics steps)" ||
  fail "remote $(jq -c '{half_steps_completed, physics_steps, speed}' "$work/sim.json") vs CLI $(jq -c '{half_steps_completed, physics_steps, speed}' "$work/cli.json")"
[ "$(jq -r .source_job "$work/sim.json")" = "$gait" ] && pass "the result names its source job" || fail "source_job"

magic() { curl -sf "$1" | head -c "$2" | od -An -c | tr -d ' \n'; }
[ "$(magic "$api/v1/jobs/$sim/animation.gif?width=160&height=120" 6)" = GIF89a ] && pass "animation.gif" || fail "animation.gif"
[[ $(magic "$api/v1/jobs/$sim/plots/limit-cycle.png?width=200&height=150" 4) == *PNG ]] && pass "limit-cycle.png" || fail "limit-cycle.png"

# a long simulation: its progress comes through the store, a cancel reaches the worker
long=$(curl -sf -XPOST "$api/v1/jobs/$gait/simulations" -H 'Content-Type: application/json' \
  -d '{"half_steps": 40, "timestep": 0.0001, "max_time": 60}' | jq -r .id)
seen=""
for _ in $(seq 1 300); do
  seen=$(curl -sf "$api/v1/jobs/$long" | jq -r '.progress.simulated_time // empty')
  [ -n "$seen" ] && break
  sleep 0.1
done
[ -n "$seen" ] && pass "progress through the store: $seen s simulated" || fail "no simulation progress reached the API"
curl -sf -XPOST "$api/v1/jobs/$long/cancel" >/dev/null
doc=$(wait_status "$long" 30 '^(succeeded|failed|cancelled)$')
[ "$(jq -r .status <<<"$doc")" = cancelled ] && pass "the running simulation was cancelled on the worker" ||
  fail "after cancel: $(jq -c '{status, error}' <<<"$doc")"

((failures == 0)) && echo "pg_simulation: all passed" || echo "pg_simulation: $failures failed"
exit $((failures > 0))
