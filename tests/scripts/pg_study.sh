#!/usr/bin/env bash
# A design study end to end on a real PostgreSQL 15 (started here, tests/scripts/lib/pg_env.sh):
# one `serve --workers 0` API front end and three `gaitsynth worker` processes; a study of
# 5 torso masses × 4 femur lengths × 3 speeds = 60 cells near RABBIT, submitted with POST
# /v1/studies and followed over SSE to its end. Then
#   - every cell is in the store exactly once (one job, one link, one result, one attempt), and
#     the cells were spread over more than one worker;
#   - the cells table (JSON pages and CSV) has each cell once, with the stored criteria;
#   - each cell equals the same optimization run in-process (`gaitsynth study --replay` of its
#     result: same robot, limits, solver, speed and warm start) to 1e-9 relative in C_Γ, and
#     most cells were warm-started from a neighbour;
#   - a bad study is refused with every bad field named; the finished study is deleted.
# Registered with CTest: bash tests/scripts/pg_study.sh <gaitsynth-binary> <source-dir>
set -uo pipefail
binary=$1 src=$2
for tool in curl jq; do
  command -v $tool >/dev/null || { echo "SKIPPED: $tool is not installed (scripts/install-deps.sh installs it)"; exit 0; }
done
source "$src/tests/scripts/lib/pg_env.sh"
pg_available || { echo "SKIPPED: PostgreSQL 15 is not installed (scripts/install-deps.sh installs postgresql-15)"; exit 0; }

work=$(mktemp -d /tmp/gaitsynth-study-XXXXXX)
declare -A pids=()
failures=0
cleanup() {
  for name in "${!pids[@]}"; do kill -KILL "${pids[$name]}" 2>/dev/null; done
  wait 2>/dev/null
  if ((failures)); then for f in "$work"/*.log; do echo "--- $f"; tail -15 "$f"; done; fi
  rm -rf "$work"
}
trap cleanup EXIT
pass() { printf 'ok    %s\n' "$*"; }
fail() { printf 'FAIL  %s\n' "$*"; failures=$((failures + 1)); }
wait_for() {  # seconds 'condition' (evaluated again at every try)
  local end=$((SECONDS + $1)); shift
  while ((SECONDS < end)); do eval "$1" && return 0; sleep 0.2; done
  return 1
}

pg_start || { echo "FAIL: could not start PostgreSQL"; exit 1; }
url=$(pg_new_database study) || { echo "FAIL: createdb"; exit 1; }
sql() { pg_psql -d study -c "$1" 2>/dev/null; }

"$binary" serve --store "$url" --workers 0 --port 0 --port-file "$work/api.port" --log-level warn 2>"$work/api.log" &
pids[api]=$!
wait_for 30 '[ -s "$work/api.port" ]' || { fail "the API did not start"; exit 1; }
api="http://127.0.0.1:$(cat "$work/api.port")"
for w in w1 w2 w3; do
  "$binary" worker --store "$url" --lease 5 --poll 0.5 --name "$w" --log-level info 2>"$work/$w.log" &
  pids[$w]=$!
done
pass "PostgreSQL 15 on port $PG_PORT, the API at $api, workers w1 w2 w3"

# the default solver: each cell a fraction of a second, all feasible (an iteration cap on coarse
# grids, cheaper once, now costs more and ends some cells short of feasibility)
cat >"$work/study.json" <<'JSON'
{"name": "torso mass x femur length",
 "base": {"solver": {"time_limit_s": 120}},
 "axes": [{"field": "robot.links.torso.mass", "from": 10, "to": 14, "steps": 5},
          {"field": "robot.links.femur.length", "values": [0.38, 0.39, 0.4, 0.41]}],
 "speeds": [0.25, 0.3, 0.35]}
JSON
CELLS=60

# a bad study: every bad field named
bad='{"axes": [{"field": "robot.links.torso.nope", "values": [1]}, {"field": "robot.name", "values": [1]},
      {"field": "limits.max_joint_rate", "from": 1, "to": 2, "steps": 0}], "speeds": [0.3, "x"]}'
code=$(curl -s -o "$work/bad.json" -w '%{http_code}' -XPOST "$api/v1/studies" -H 'Content-Type: application/json' -d "$bad")
named=$(jq -r '[.errors[].field] | join(" ")' "$work/bad.json" 2>/dev/null)
[ "$code" = 400 ] && [ "$named" = "axes[0].field axes[1].field axes[2].steps speeds[1]" ] &&
  pass "a bad study is 400 naming $named" || fail "bad study: $code $(head -c 300 "$work/bad.json")"
too_many='{"axes": [{"field": "robot.links.tibia.mass", "from": 1, "to": 5, "steps": 1000},
           {"field": "robot.links.femur.mass", "from": 1, "to": 5, "steps": 1000}], "speeds": [0.3]}'
code=$(curl -s -o "$work/many.json" -w '%{http_code}' -XPOST "$api/v1/studies" -H 'Content-Type: application/json' -d "$too_many")
[ "$code" = 400 ] && jq -e '.field == "axes" and (.detail | contains("10000"))' "$work/many.json" >/dev/null &&
  pass "a study of 10^6 cells is refused (the cell limit)" || fail "too many cells: $code $(head -c 300 "$work/many.json")"

# the study
headers=$(curl -s -D - -o "$work/created.json" -XPOST "$api/v1/studies" -H 'Content-Type: application/json' -d @"$work/study.json")
id=$(jq -r .id "$work/created.json")
if [[ $id =~ ^[0-9a-f]{32}$ ]] && grep -qi "^location: /v1/studies/$id" <<<"$headers" && grep -q '^HTTP/1.1 202' <<<"$headers"; then
  pass "POST /v1/studies: 202, Location /v1/studies/$id, $(jq .cells "$work/created.json") cells"
else
  fail "POST /v1/studies: $(head -c 300 "$work/created.json")"
  exit 1
fi
curl -sN --max-time 240 "$api/v1/studies/$id/events" >"$work/sse.txt" 2>/dev/null &
sse=$!
status() { curl -sf "$api/v1/studies/$id" | jq -r .status; }
wait_for 240 '[ "$(status)" = succeeded ]' || fail "the study did not finish: $(curl -s "$api/v1/studies/$id" | jq -c .counts)"
curl -sf "$api/v1/studies/$id" >"$work/study-done.json"
jq -e ".counts == {\"queued\": 0, \"running\": 0, \"done\": $CELLS, \"feasible\": $CELLS, \"failed\": 0, \"cancelled\": 0}
       and .progress == 1 and .eta_s == 0" "$work/study-done.json" >/dev/null &&
  pass "the study succeeded: $(jq -c .counts "$work/study-done.json"), $(jq .elapsed_s "$work/study-done.json") s" ||
  fail "finished study: $(jq -c '{counts, progress, eta_s}' "$work/study-done.json")"
wait "$sse" 2>/dev/null
progress_events=$(grep -c '^event: progress' "$work/sse.txt")
grep -q '^event: end' "$work/sse.txt" && ((progress_events >= 1)) &&
  pass "SSE: $progress_events progress events, then the end" || fail "SSE: $(tail -c 300 "$work/sse.txt")"

# --- what the store holds -------------------------------------------------------------------------
rows=$(sql "SELECT COUNT(*), COUNT(DISTINCT c.cell_index), MIN(c.cell_index), MAX(c.cell_index),
                   SUM(CASE WHEN j.status = 'succeeded' AND j.kind = 'study_cell' AND j.attempts = 1 THEN 1 ELSE 0 END),
                   COUNT(r.job_id)
            FROM study_cells c JOIN jobs j ON j.id = c.job_id LEFT JOIN results r ON r.job_id = j.id WHERE c.study_id = '$id'")
[ "$rows" = "$CELLS|$CELLS|0|$((CELLS - 1))|$CELLS|$CELLS" ] && pass "every cell once: one job, one link, one result, one attempt" ||
  fail "cells: count|distinct|min|max|succeeded once|results = $rows"
workers=$(sql "SELECT COUNT(DISTINCT worker) FROM jobs WHERE kind = 'study_cell'")
((workers >= 2)) && pass "the cells ran on $workers workers" || fail "the cells ran on $workers workers"

# --- the cells table ------------------------------------------------------------------------------
: >"$work/pages.jsonl"
token=
for _ in $(seq 1 10); do
  curl -sf "$api/v1/studies/$id/cells?page_size=25${token:+&page_token=$token}" >"$work/page.json" || break
  jq -c '.cells[]' "$work/page.json" >>"$work/pages.jsonl"
  token=$(jq -r '.next_page_token // empty' "$work/page.json")
  [ -n "$token" ] || break
done
paged=$(jq -s '[.[].index] == [range(0; '"$CELLS"')]' "$work/pages.jsonl")
[ "$paged" = true ] && pass "pages of 25: each cell once, in index order" || fail "paged cells: $(jq -s -c '[.[].index]' "$work/pages.jsonl")"
curl -sf "$api/v1/studies/$id/cells?format=csv" >"$work/cells.csv"
header=$(sed -n 2p "$work/cells.csv")
[ "$(head -c 26 "$work/cells.csv")" = "# gaitsynth.study_cells/1 " ] &&
  [ "$header" = "index,robot.links.torso.mass,robot.links.femur.length,speed,status,feasible,criterion,step_length,single_support_duration,double_support_duration,limiting_constraint,elapsed_s" ] &&
  [ "$(tail -n +3 "$work/cells.csv" | cut -d, -f1 | sort -n | uniq | wc -l)" = $CELLS ] &&
  [ "$(tail -n +3 "$work/cells.csv" | wc -l)" = $CELLS ] &&
  pass "CSV: the comment line, the header, $CELLS rows" || fail "CSV: $(head -3 "$work/cells.csv")"
# the grid by index: masses 10 11 12 13 14, the CSV row of cell 13 is mass 11, femur 0.38, speed 0.3
[ "$(awk -F, '$1 == 13 { print $2 "," $3 "," $4 }' "$work/cells.csv")" = "11,0.38,0.3" ] &&
  pass "cell 13 is torso 11 kg, femur 0.38 m, 0.3 m/s" || fail "cell 13: $(awk -F, '$1 == 13' "$work/cells.csv")"

# --- each cell equals the same optimization in-process --------------------------------------------
mkdir -p "$work/results"
jq -r '"\(.index) \(.job)"' "$work/pages.jsonl" | while read -r index job; do
  curl -sf "$api/v1/jobs/$job/result" >"$work/results/$index.json"
done
warm=$(cat "$work/results"/*.json | jq -s '[.[] | select(.study.warm_start != null)] | length')
((warm >= CELLS / 2)) && pass "$warm of $CELLS cells were warm-started from a finished neighbour" || fail "only $warm cells warm-started"
replay_one() {  # index: prints "index stored replayed"
  local stored replayed
  stored=$(jq -r .criterion "$work/results/$1.json")
  replayed=$("$binary" study --replay "$work/results/$1.json" | sed -n 's/.*criterion \([^ ]*\) .*/\1/p')
  echo "$1 $stored $replayed"
}
export -f replay_one
export binary work
seq 0 $((CELLS - 1)) | xargs -P 2 -I{} bash -c 'replay_one {}' >"$work/replay.txt"
mismatch=$(awk '{ d = $2 - $3; if (d < 0) d = -d; s = $2 < 0 ? -$2 : $2; if ($3 == "" || d > 1e-9 * s) n++ } END { print n + 0 }' "$work/replay.txt")
replayed=$(wc -l <"$work/replay.txt")
csv_mismatch=$(awk 'NR == FNR { c[$1] = $2; next } FNR > 2 { split($0, f, ","); d = f[7] - c[f[1]]; if (d < 0) d = -d; if (d > 1e-9 * c[f[1]]) n++ } END { print n + 0 }' \
  "$work/replay.txt" FS=, "$work/cells.csv")
((mismatch == 0 && replayed == CELLS && csv_mismatch == 0)) &&
  pass "all $CELLS cells equal the in-process optimization to 1e-9 relative (and the CSV's criteria the stored ones)" ||
  { fail "$mismatch of $replayed cells differ from in-process, $csv_mismatch CSV rows"; head -3 "$work/replay.txt"; }

# --- delete --------------------------------------------------------------------------------------
code=$(curl -s -o /dev/null -w '%{http_code}' -XDELETE "$api/v1/studies/$id")
left=$(sql "SELECT (SELECT COUNT(*) FROM jobs WHERE kind = 'study_cell') || '|' || (SELECT COUNT(*) FROM study_cells) || '|' || (SELECT COUNT(*) FROM studies)")
[ "$code" = 204 ] && [ "$left" = "0|0|0" ] && [ "$(curl -s -o /dev/null -w '%{http_code}' "$api/v1/studies/$id")" = 404 ] &&
  pass "DELETE: 204, the cells, links and study gone, then 404" || fail "delete: $code, left $left"

for name in "${!pids[@]}"; do
  kill -TERM "${pids[$name]}"
  wait "${pids[$name]}"; rc=$?
  ((rc == 0)) || fail "$name exited $rc after SIGTERM"
  unset "pids[$name]"
done
((failures == 0)) && pass "all processes stopped cleanly"
exit $((failures > 0))
