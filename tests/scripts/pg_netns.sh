#!/usr/bin/env bash
# Machines of their own: PostgreSQL, one API process and two workers each in a network namespace
# created here, joined to the database's namespace by veth links with addresses that exist only
# inside those namespaces (10.231.N.0/30). One worker's link is cut while it runs a job: its lease
# (2 s) expires, the other worker redoes the job; when the link comes back the cut-off worker's
# late result is refused by the lease token, and the stored result is the other worker's.
# Needs root and network namespaces (ip netns); says SKIPPED otherwise.
# Registered with CTest: bash tests/scripts/pg_netns.sh <gaitsynth-binary> <source-dir>
set -uo pipefail
binary=$1 src=$2
LEASE=2
for tool in ip curl jq; do
  command -v $tool >/dev/null || { echo "SKIPPED: $tool is not installed"; exit 0; }
done
source "$src/tests/scripts/lib/pg_env.sh"
pg_available || { echo "SKIPPED: PostgreSQL 15 is not installed"; exit 0; }
[ "$(id -u)" = 0 ] || { echo "SKIPPED: network namespaces need root"; exit 0; }
tag=gs$$
if ! ip netns add "$tag-probe" 2>/dev/null; then
  echo "SKIPPED: network namespaces are not permitted here (ip netns add failed)"
  exit 0
fi
ip netns del "$tag-probe"

work=$(mktemp -d /tmp/gaitsynth-netns-XXXXXX)
declare -A pids=()
failures=0
names=(db api w1 w2)
cleanup() {
  for n in "${!pids[@]}"; do kill -KILL "${pids[$n]}" 2>/dev/null; done
  # everything still running inside the namespaces, then only the processes this script started
  # (a bare `wait` would also wait for helpers the library left in the background)
  for n in "${names[@]}"; do ip netns pids "$tag-$n" 2>/dev/null | xargs -r kill -KILL 2>/dev/null; done
  for n in "${!pids[@]}"; do wait "${pids[$n]}" 2>/dev/null; done
  if ((failures)); then for f in "$work"/*.log; do echo "--- $f"; tail -12 "$f"; done; fi
  for n in "${names[@]}"; do ip netns del "$tag-$n" 2>/dev/null; done
  rm -rf "$work"
}
trap cleanup EXIT
pass() { printf 'ok    %s\n' "$*"; }
fail() { printf 'FAIL  %s\n' "$*"; failures=$((failures + 1)); }
in_ns() { local ns=$1; shift; ip netns exec "$tag-$ns" "$@"; }

# db <-> api (10.231.1.0/30), db <-> w1 (10.231.2.0/30), db <-> w2 (10.231.3.0/30)
for n in "${names[@]}"; do ip netns add "$tag-$n" && in_ns "$n" ip link set lo up; done
i=0
for n in api w1 w2; do
  i=$((i + 1))
  ip link add "$tag-d$i" type veth peer name "$tag-$n" || { fail "veth"; exit 1; }
  ip link set "$tag-d$i" netns "$tag-db"
  ip link set "$tag-$n" netns "$tag-$n"
  in_ns db ip addr add "10.231.$i.1/30" dev "$tag-d$i"
  in_ns db ip link set "$tag-d$i" up
  in_ns "$n" ip addr add "10.231.$i.2/30" dev "$tag-$n"
  in_ns "$n" ip link set "$tag-$n" up
  declare "db_addr_$n=10.231.$i.1"
done
if ip addr show | grep -q '10\.231\.'; then fail "a namespace address leaked into the host namespace"; fi
pass "namespaces $tag-{db,api,w1,w2} linked by veth; their addresses are not in the host namespace"

PG_NETNS="$tag-db" PG_LISTEN="10.231.1.1,10.231.2.1,10.231.3.1" PG_TRUST_NET="10.231.0.0/16" pg_start ||
  { fail "could not start PostgreSQL in $tag-db"; exit 1; }
export PG_NETNS="$tag-db"
pg_psql -d postgres -c 'CREATE DATABASE netns' >/dev/null
url_for() { echo "postgresql://postgres@$1:$PG_PORT/netns?connect_timeout=3"; }
sql() { pg_psql -d netns -c "$1" 2>/dev/null; }

in_ns api "$binary" serve --store "$(url_for "$db_addr_api")" --workers 0 --max-multistart 16 --port 0 --port-file "$work/api.port" \
  --lease $LEASE --log-level warn 2>"$work/api.log" &
pids[api]=$!
for w in w1 w2; do
  addr_var="db_addr_$w"
  in_ns "$w" "$binary" worker --store "$(url_for "${!addr_var}")" --lease $LEASE --poll 0.5 --name "$w" 2>"$work/$w.log" &
  pids[$w]=$!
done
for _ in $(seq 1 300); do [ -s "$work/api.port" ] && break; sleep 0.1; done
port=$(cat "$work/api.port" 2>/dev/null) || { fail "the API did not start"; exit 1; }
pass "PostgreSQL in $tag-db on port $PG_PORT; API in $tag-api; workers in $tag-w1 and $tag-w2"


submit() {
  in_ns api curl -sf -XPOST "http://127.0.0.1:$port/v1/jobs" -H 'Content-Type: application/json' \
    -d "{\"speed\": $1, \"solver\": {\"multistart\": 16, \"seed\": 3, \"time_limit_s\": 120}}" | jq -r .id
}
ids=()
for s in 0.30 0.31 0.32 0.33; do ids+=("$(submit $s)"); done
[[ ${ids[0]} =~ ^[0-9a-f]{32}$ ]] && pass "4 jobs submitted through the API in its namespace" || { fail "submit: ${ids[0]}"; exit 1; }

cut_job=
for _ in $(seq 1 300); do
  cut_job=$(sql "SELECT id FROM jobs WHERE status = 'running' AND worker = 'w1' LIMIT 1")
  [ -n "$cut_job" ] && break
  sleep 0.1
done
[ -n "$cut_job" ] || { fail "w1 never ran a job"; exit 1; }
in_ns db ip link set "$tag-d2" down   # w1's link
pass "w1's link cut while it runs $cut_job"
redone=0
for _ in $(seq 1 600); do
  st=$(sql "SELECT status || ':' || COALESCE(worker, '') FROM jobs WHERE id = '$cut_job'")
  [ "$st" = "succeeded:w2" ] && { redone=1; break; }
  sleep 0.1
done
((redone)) && pass "its lease expired and w2 finished $cut_job" || fail "$cut_job not redone by w2 (now $st)"
in_ns db ip link set "$tag-d2" up
pass "w1's link restored"
refused=0
for _ in $(seq 1 300); do
  grep -q "\"result_refused\".*$cut_job\|$cut_job.*\"result_refused\"" "$work/w1.log" && { refused=1; break; }
  grep -q "\"lease_lost\".*$cut_job\|$cut_job.*\"lease_lost\"" "$work/w1.log" && { refused=1; break; }
  sleep 0.1
done
((refused)) && pass "w1's late result for $cut_job was refused (lease lost)" || fail "w1 logged no refusal for $cut_job"
for _ in $(seq 1 600); do
  [ "$(sql "SELECT COUNT(*) FROM jobs WHERE status = 'succeeded'")" = 4 ] && break
  sleep 0.1
done
[ "$(sql "SELECT COUNT(*) FROM jobs WHERE status = 'succeeded'")" = 4 ] && pass "all 4 jobs succeeded" || fail "not all jobs succeeded"
[ "$(sql "SELECT worker FROM jobs WHERE id = '$cut_job'")" = w2 ] && pass "the stored result of $cut_job is w2's" ||
  fail "the stored result of $cut_job is not w2's"
# (graceful stops are tested by pg_scaleout.sh; here the processes are simply ended by cleanup)
pg_stop
exit $((failures > 0))
