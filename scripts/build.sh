#!/usr/bin/env bash
# Configures and builds gaitsynth in Release into ./build.
# Extra arguments go to `cmake --build` (e.g. `--target gaitsynth`, as docker/Dockerfile does).
# Environment:
#   GAITSYNTH_TESTS=OFF   configure without the tests and benchmarks (no GoogleTest or Google
#                         Benchmark needed: the Dockerfile's build stage)
#   GAITSYNTH_WERROR=ON   warnings are errors (CI)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cmake -S "$root" -B "$root/build" -DCMAKE_BUILD_TYPE=Release \
  -DGAITSYNTH_TESTS="${GAITSYNTH_TESTS:-ON}" -DGAITSYNTH_WERROR="${GAITSYNTH_WERROR:-OFF}" >/dev/null
cmake --build "$root/build" -j "$(nproc)" "$@"
