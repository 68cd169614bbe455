#!/usr/bin/env bash
# `gaitsynth simulate` and `gaitsynth export` end to end: exit codes 0 (walks), 1 (falls), 2 (bad
# arguments), and the documents they write.
set -euo pipefail
bin="$1"
dir="$(mktemp -d)"
trap 'rm -rf "$dir"' EXIT
fail() { echo "FAIL: $*"; exit 1; }

"$bin" optimize --speed 0.3 --out "$dir/r.json" > /dev/null
"$bin" simulate --result "$dir/r.json" --half-steps 6 --out "$dir/s.json" > "$dir/out.txt" || fail "the optimum should walk (exit $?)"
grep -q "walks 6 half steps" "$dir/out.txt" || fail "verdict: $(cat "$dir/out.txt")"
python3 - "$dir/s.json" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
assert d["schema"] == "gaitsynth.simulation/1", d["schema"]
assert d["walked"] and d["half_steps_completed"] == 6
assert len(d["samples"]) > 100 and "joint_angles" in d["samples"][0]
PY
set +e
"$bin" simulate --result "$dir/r.json" --half-steps 8 --push 80@1.2 > "$dir/out.txt"; rc=$?
set -e
[ "$rc" = 1 ] || fail "a large push should fall with exit 1, got $rc"
grep -q "falls at" "$dir/out.txt" || fail "fall verdict: $(cat "$dir/out.txt")"
for bad in "--half-steps 0" "--push 3x" "--friction -1" "--mass-scale nan"; do
  set +e
  # shellcheck disable=SC2086
  "$bin" simulate --result "$dir/r.json" $bad > /dev/null 2> "$dir/err.txt"; rc=$?
  set -e
  [ "$rc" = 2 ] || fail "$bad: expected exit 2, got $rc"
  [ "$(wc -l < "$dir/err.txt")" = 1 ] || fail "$bad: expected one error line"
done
"$bin" export --virtual-constraints --result "$dir/r.json" --out "$dir/vc.json"
python3 -c "import json,sys; d=json.load(open(sys.argv[1])); assert d['schema']=='gaitsynth.virtual_constraints/1'; assert len(d['single_support']['joints']['stance_knee']['bezier'])==5" "$dir/vc.json"
"$bin" export --mjcf | grep -q '<mujoco model="rabbit">' || fail "export --mjcf"
echo "simulate CLI: ok"
