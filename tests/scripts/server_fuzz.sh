#!/usr/bin/env bash
# Fuzzes the server's request parsing and validation (server/requests.cpp, and the settings of a
# simulation request: server/simulation_settings.cpp, sim/simulation_io.cpp) with libFuzzer, briefly:
# builds tests/scripts/server_fuzz_target.cpp with Debian's clang (-fsanitize=fuzzer,address,
# undefined) against the parsing sources and the already built engine library, seeds it with valid
# and invalid requests, and runs it for GAITSYNTH_FUZZ_SECONDS (default 20). A crash, a sanitizer
# report or an exception other than a 4xx ApiError fails the test.
#   bash tests/scripts/server_fuzz.sh <gaitsynth-binary> <source-dir>
set -euo pipefail
binary="$1"
src="$(cd "$2" && pwd)"
build="$(cd "$(dirname "$binary")" && pwd)"
seconds="${GAITSYNTH_FUZZ_SECONDS:-20}"
engine_lib="$build/libgaitsynth_engine.a"

cxx="$(command -v clang++ || command -v clang++-14 || true)"
[ -n "$cxx" ] || { echo "server_fuzz: clang++ not found (Debian packages clang, libclang-rt-14-dev)" >&2; exit 1; }
[ -f "$engine_lib" ] || { echo "server_fuzz: $engine_lib not built" >&2; exit 1; }

work="$(mktemp -d "${TMPDIR:-/tmp}/gaitsynth-fuzz-XXXXXX")"
trap 'rm -rf "$work"' EXIT

echo "server_fuzz: building with $cxx"
flags=(-std=c++20 -O1 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined
       -I"$src" -I/usr/include/eigen3 -DNDEBUG)
objects=()
for f in tests/scripts/server_fuzz_target.cpp server/requests.cpp server/problem.cpp server/http_util.cpp \
         server/simulation_settings.cpp sim/simulation_io.cpp sim/simulation_settings.cpp engine/io/documents.cpp; do
  o="$work/$(echo "${f%.cpp}" | tr / _).o"  # server/ and sim/ both have a simulation_settings.cpp
  # two compilers at a time: the machine is shared with the rest of the test suite
  while [ "$(jobs -rp | wc -l)" -ge 2 ]; do wait -n; done
  "$cxx" "${flags[@]}" -c "$src/$f" -o "$o" &
  objects+=("$o")
done
while [ "$(jobs -rp | wc -l)" -gt 0 ]; do wait -n; done
for o in "${objects[@]}"; do [ -f "$o" ] || { echo "server_fuzz: compiling failed" >&2; exit 1; }; done
"$cxx" "${flags[@]}" "${objects[@]}" "$engine_lib" -lnlopt -lpthread -o "$work/fuzz"

# seeds: mode byte, then the input
corpus="$work/corpus"
mkdir -p "$corpus"
seed() { printf '%b' "$1" > "$corpus/seed$((++n))"; }
n=0
seed '\x00{"speed": 0.3}'
seed '\x00{"speed": 0.5, "coulomb_friction": false, "robot": {"links": {"torso": {"mass": 13}}}, "limits": {"torque_template": [[0, 140], [12, 140]]}, "solver": {"time_limit_s": 2, "algorithm": "auglag", "friction_smoothing": [0.2, 0.05]}}'
seed '\x00{"speed": 0.3, "warm_start": "0123456789abcdef0123456789abcdef"}'
seed '\x00{"speed": 1e400}'
seed '\x00{"speed": 0.3, "speed": 0.4}'
seed '\x00{"speed": 0.3, "robot": {"schema": "gaitsynth.robot/1", "friction": {"coulomb": {"hip": 3, "knee": 3}}}}'
seed '\x01{"speeds": [0.2, 0.3, 0.4]}'
seed '\x01{"speeds": [0.3, "x"], "limits": {"joint_stops": {"hip": {"min": -3, "max": -1}}}}'
seed '\x02half_steps=2&dt=0.005&format=csv'
seed '\x02dt=1e-2&point=3'
seed '\x03page_size=20&status=queued,running&page_token=p1a'
seed '\x04width=640&height=480&half_steps=2'
seed '\x05pqmyv4sfj6ue0'
seed '\x05"abc", W/"def"'
seed '\x06'
seed '\x06{}'
seed '\x06{"half_steps": 20, "push": {"impulse": 2, "time": 2.0}, "friction": 0.5, "mass_scale": {"torso": 1.1}}'
seed '\x06{"half_steps": 6, "timestep": 0.0005, "gains": {"single_support": {"kp": 4000, "kd": 100}}, "double_support_control": "pd", "fall": {"max_foot_slip": 0.05}}'
seed '\x06{"pushes": [{"impulse": -5, "time": 1}, {"impulse": 3, "time": 2.5}], "max_time": 30, "sample_dt": 0.005, "speed_regulation_gain": 0.5}'
seed '\x06{"half_steps": 500, "max_time": 1e9, "timestep": 1e-6}'
seed '\x06{"push": {"impulse": 10}, "mass_scale": {"torso": 0}, "source_job": "x", "point": 2}'
seed '\x06{"friction": null, "slope": "up", "initial_alpha_dot_error": 1e400, "fall": {"min_hip_height": -1}}'
seed '\x06[1, 2]'
seed '\x06{"double_support_duration": "planned", "double_support_control": "computed_torque"}'
seed '\x06{"double_support_duration": "fixed"}'

cat > "$work/dict" <<'DICT'
"\"speed\""
"\"speeds\""
"\"robot\""
"\"links\""
"\"torso\""
"\"femur\""
"\"tibia\""
"\"mass\""
"\"com\""
"\"limits\""
"\"torque_template\""
"\"joint_stops\""
"\"solver\""
"\"time_limit_s\""
"\"multistart\""
"\"friction_smoothing\""
"\"warm_start\""
"\"coulomb_friction\""
"\"schema\""
"\"half_steps\""
"\"max_time\""
"\"timestep\""
"\"gains\""
"\"single_support\""
"\"double_support\""
"\"kp\""
"\"kd\""
"\"mass_scale\""
"\"torso_mass_add\""
"\"friction\""
"\"slope\""
"\"initial_alpha_dot_error\""
"\"push\""
"\"pushes\""
"\"impulse\""
"\"time\""
"\"sample_dt\""
"\"speed_regulation_gain\""
"\"double_support_control\""
"\"double_support_duration\""
"\"planned\""
"\"fall\""
"\"max_foot_slip\""
"1e400"
"-0"
"true"
"null"
"half_steps="
"dt="
"format=csv"
"point="
"page_size="
"page_token="
"status="
"width="
"&"
DICT

echo "server_fuzz: running for ${seconds}s"
ASAN_OPTIONS="detect_leaks=1:abort_on_error=1" UBSAN_OPTIONS="print_stacktrace=1" \
  "$work/fuzz" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -max_len=4096 \
  -dict="$work/dict" -print_final_stats=1 -artifact_prefix="$work/" "$corpus" 2>"$work/fuzz.log" || {
  status=$?
  tail -60 "$work/fuzz.log" >&2
  for crash in "$work"/crash-* "$work"/leak-* "$work"/timeout-*; do
    [ -f "$crash" ] && { echo "server_fuzz: failing input ($crash):" >&2; od -c "$crash" | head -20 >&2; }
  done
  exit "$status"
}
grep -E "^stat::number_of_executed_units|^stat::peak_rss_mb" "$work/fuzz.log" || true
echo "server_fuzz: no failures"
