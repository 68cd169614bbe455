#!/usr/bin/env bash
# The shared queue end to end on a real PostgreSQL 15 (started here, tests/scripts/lib/pg_env.sh):
# two `serve --workers 0` API front ends and three `gaitsynth worker` processes share one store
# while, during one batch of jobs,
#   1. a worker is killed with SIGKILL in the middle of a job: its lease (2 s here) expires, another
#      worker runs the job again; nothing is lost and no job is done twice;
#   2. PostgreSQL is stopped and started again: workers and API processes reconnect, the batch ends;
#   3. a worker is paused with SIGSTOP past its lease while running a job, another worker redoes
#      the job, then SIGCONT: the paused worker's late result is refused (lease token) and the
#      stored result stays the new one.
# Then every job must have succeeded exactly once, with the criterion of the same request run
# in-process by `serve --data` (SQLite, its own worker threads) to 1e-9 relative; a job submitted
# through one API process is followed to its end over SSE on the other.
# Registered with CTest: bash tests/scripts/pg_scaleout.sh <gaitsynth-binary> <source-dir>
set -uo pipefail
binary=$1 src=$2
JOBS=${GAITSYNTH_SCALEOUT_JOBS:-60}
LEASE=2
for tool in curl jq; do
  command -v $tool >/dev/null || { echo "SKIPPED: $tool is not installed (scripts/install-deps.sh installs it)"; exit 0; }
done
source "$src/tests/scripts/lib/pg_env.sh"
pg_available || { echo "SKIPPED: PostgreSQL 15 is not installed (scripts/install-deps.sh installs postgresql-15)"; exit 0; }

work=$(mktemp -d /tmp/gaitsynth-scaleout-XXXXXX)
declare -A pids=()
failures=0
cleanup() {
  for name in "${!pids[@]}"; do kill -CONT "${pids[$name]}" 2>/dev/null; kill -KILL "${pids[$name]}" 2>/dev/null; done
  wait 2>/dev/null
  if ((failures)); then for f in "$work"/*.log; do echo "--- $f"; tail -15 "$f"; done; fi
  rm -rf "$work"
}
trap cleanup EXIT
pass() { printf 'ok    %s\n' "$*"; }
fail() { printf 'FAIL  %s\n' "$*"; failures=$((failures + 1)); }

pg_start || { echo "FAIL: could not start PostgreSQL"; exit 1; }
url=$(pg_new_database scaleout) || { echo "FAIL: createdb"; exit 1; }
sql() { pg_psql -d scaleout -c "$1" 2>/dev/null; }

start_api() {  # name extra-args...
  local name=$1; shift
  "$binary" serve --port 0 --port-file "$work/$name.port" --log-level warn --queue-length 1000 --max-attempts 5 --max-multistart 12 "$@" \
    2>"$work/$name.log" &
  pids[$name]=$!
  for _ in $(seq 1 300); do [ -s "$work/$name.port" ] && break; sleep 0.1; done
  [ -s "$work/$name.port" ] || { fail "$name did not start"; exit 1; }
  eval "port_$name=\$(cat \"$work/$name.port\")"
}
start_worker() {
  "$binary" worker --store "$url" --lease $LEASE --poll 0.5 --max-attempts 5 --name "$1" --log-level info 2>"$work/$1.log" &
  pids[$1]=$!
}
# a cheap, deterministic optimization (iteration-limited, coarse grids; never the time limit);
# the last job of each third is a slower one (full iterations, twelve random starts; seconds) for
# the faults to hit in the middle
job_body() {
  if [ "$2" = slow ]; then
    printf '{"speed": %s, "solver": {"multistart": 12, "seed": 7, "time_limit_s": 120}}' "$1"
  else
    printf '{"speed": %s, "solver": {"max_iterations": 6, "ss_intervals": 10, "ds_intervals": 6, "verify_ss_intervals": 24, "verify_ds_intervals": 16, "time_limit_s": 120}}' "$1"
  fi
}
is_slow() { (( $1 % (JOBS / 3) == JOBS / 3 - 1 )) && echo slow || echo quick; }
speed_of() { awk -v i="$1" 'BEGIN { printf "%.3f", 0.24 + 0.002 * i }'; }
submit() {  # port speed slow|quick -> id
  curl -sf -XPOST "http://127.0.0.1:$1/v1/jobs" -H 'Content-Type: application/json' -d "$(job_body "$2" "$3")" | jq -r .id
}
wait_for() {  # seconds 'condition' (evaluated again at every try)
  local limit=$1 end=$((SECONDS + $1)); shift
  while ((SECONDS < end)); do eval "$1" && return 0; sleep 0.1; done
  return 1
}
done_count() { sql "SELECT COUNT(*) FROM jobs WHERE status IN ('succeeded', 'failed', 'cancelled')"; }
running_on() { sql "SELECT id FROM jobs WHERE status = 'running' AND worker = '$1' LIMIT 1"; }

start_api api_a --store "$url" --workers 0 --lease $LEASE
start_api api_b --store "$url" --workers 0 --lease $LEASE
start_worker w1
start_worker w2
start_worker w3
pass "PostgreSQL 15 on port $PG_PORT, API processes on $port_api_a and $port_api_b, workers w1 w2 w3"

declare -a ids speeds
submit_range() {  # first last: job i goes through api_a when even, api_b when odd
  local i port
  for i in $(seq "$1" "$2"); do
    port=$port_api_a; ((i % 2)) && port=$port_api_b
    speeds[$i]=$(speed_of "$i")
    ids[$i]=$(submit "$port" "${speeds[$i]}" "$(is_slow "$i")")
    [[ ${ids[$i]} =~ ^[0-9a-f]{32}$ ]] || { fail "submission $i: '${ids[$i]}'"; tail -5 "$work/api_a.log" "$work/api_b.log"; exit 1; }
  done
}
# Freezes a worker that is running a job right now (SIGSTOP, then reads which job: a stopped
# worker cannot finish it any more); prints "name id", or nothing when none was caught.
catch_running_worker() {
  local name job
  for _ in $(seq 1 200); do
    name=$(sql "SELECT worker FROM jobs WHERE status = 'running' AND request LIKE '%multistart%' LIMIT 1")
    if [ -n "$name" ] && [ -n "${pids[$name]:-}" ]; then
      kill -STOP "${pids[$name]}"
      job=$(sql "SELECT id FROM jobs WHERE status = 'running' AND worker = '$name' AND request LIKE '%multistart%'")
      if [ -n "$job" ]; then echo "$name $job"; return 0; fi
      kill -CONT "${pids[$name]}"
    fi
    sleep 0.05
  done
  return 1
}
third=$((JOBS / 3))

# 1. kill -9 a worker in the middle of a job
submit_range 0 $((third - 1))
follow=${ids[0]}  # SSE across processes: submitted through api_a, followed on api_b to its end
curl -sN --max-time 150 "http://127.0.0.1:$port_api_b/v1/jobs/$follow/events" >"$work/sse.txt" 2>/dev/null &
sse_pid=$!
if read -r killed_worker killed_job < <(catch_running_worker); then
  kill -KILL "${pids[$killed_worker]}"; unset "pids[$killed_worker]"
  start_worker w4
  pass "$killed_worker killed with SIGKILL while running $killed_job; w4 started"
else
  fail "no worker was caught running a job"
fi

# 2. PostgreSQL stopped and started again while jobs run
submit_range "$third" $((2 * third - 1))
wait_for 30 '[ -n "$(sql "SELECT id FROM jobs WHERE status = '"'"'running'"'"' AND request LIKE '"'"'%multistart%'"'"'")" ]' ||
  fail "nothing running before the restart"
before=$(done_count)
pg_restart 1 && pass "PostgreSQL restarted while jobs were running ($before of $((2 * third)) finished)"

# 3. SIGSTOP a worker past its lease while it runs a job, SIGCONT once another worker redid it
submit_range $((2 * third)) $((JOBS - 1))
pass "$JOBS jobs submitted through both API processes"
if read -r paused_worker paused_job < <(catch_running_worker); then
  if wait_for 90 '[ "$(sql "SELECT status FROM jobs WHERE id = '"'"'$paused_job'"'"'")" = succeeded ]'; then
    redone_by=$(sql "SELECT worker FROM jobs WHERE id = '$paused_job'")
    [ "$redone_by" != "$paused_worker" ] && pass "$paused_worker paused with SIGSTOP on $paused_job; redone by $redone_by" ||
      fail "redone by the paused worker itself"
  else
    fail "the paused worker's job $paused_job was not redone"
  fi
  kill -CONT "${pids[$paused_worker]}"
else
  fail "no worker was caught running a job to pause"
fi

wait_for 150 '[ "$(done_count)" -ge "$JOBS" ]' || fail "only $(done_count) of $JOBS jobs finished"
if [ -n "${paused_job:-}" ]; then
  wait_for 20 'grep -q "result_refused.*$paused_job\|$paused_job.*result_refused" "$work/$paused_worker.log"' &&
    pass "$paused_worker's late result for $paused_job was refused (lease token)" ||
    fail "$paused_worker logged no refused result for $paused_job"
fi

# --- what the store holds --------------------------------------------------------------------
rows=$(sql "SELECT COUNT(*), COUNT(DISTINCT id), SUM(CASE WHEN status = 'succeeded' THEN 1 ELSE 0 END) FROM jobs")
[ "$rows" = "$JOBS|$JOBS|$JOBS" ] && pass "$JOBS rows, each job once, all succeeded" || fail "jobs table: count|distinct|succeeded = $rows"
results=$(sql "SELECT COUNT(*), COUNT(DISTINCT job_id) FROM results")
[ "$results" = "$JOBS|$JOBS" ] && pass "one result per job" || fail "results: $results"
if [ -n "${killed_job:-}" ]; then
  a=$(sql "SELECT attempts FROM jobs WHERE id = '$killed_job'")
  ((a >= 2)) && pass "the killed worker's job ran again (attempts $a)" || fail "killed job attempts $a"
fi
wait "$sse_pid" 2>/dev/null
grep -q '^event: end' "$work/sse.txt" && grep -q '"status":"succeeded"' "$work/sse.txt" &&
  pass "api_b streamed the end of a job submitted through api_a" || fail "SSE on api_b: $(tail -c 300 "$work/sse.txt")"

# --- the same requests in-process (SQLite, serve's own workers) ------------------------------
start_api ref --data "$work/ref-data" --workers 2
declare -a ref_ids
for i in $(seq 0 $((JOBS - 1))); do ref_ids[$i]=$(submit "$port_ref" "${speeds[$i]}" "$(is_slow "$i")"); done
ref_done() { [ "$(curl -sf "http://127.0.0.1:$port_ref/v1/jobs?status=queued,running&page_size=1" | jq '.jobs | length')" = 0 ]; }
wait_for 150 ref_done || fail "the in-process reference did not finish"
mismatch=0
for i in $(seq 0 $((JOBS - 1))); do
  shared=$(sql "SELECT document FROM results WHERE job_id = '${ids[$i]}'" | jq -r .criterion)
  ref=$(curl -sf "http://127.0.0.1:$port_ref/v1/jobs/${ref_ids[$i]}/result" | jq -r .criterion)
  if ! awk -v a="$shared" -v b="$ref" 'BEGIN { d = a - b; if (d < 0) d = -d; s = b < 0 ? -b : b; exit !(a != "" && d <= 1e-9 * s) }'; then
    mismatch=$((mismatch + 1))
    ((mismatch <= 3)) && echo "      speed ${speeds[$i]}: shared $shared, in-process $ref"
  fi
done
((mismatch == 0)) && pass "all $JOBS criteria equal the in-process ones to 1e-9 relative" || fail "$mismatch criteria differ"

# graceful stops: SIGTERM ends every process with 0
for name in "${!pids[@]}"; do
  kill -TERM "${pids[$name]}"
  wait "${pids[$name]}"; rc=$?
  ((rc == 0)) || fail "$name exited $rc after SIGTERM"
  unset "pids[$name]"
done
((failures == 0)) && pass "all processes stopped cleanly" 
exit $((failures > 0))
