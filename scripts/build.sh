#!/usr/bin/env bash
# Configures and builds gaitsynth in Release into ./build.
# Extra arguments go to `cmake --build` (e.g. `--target gaitsynth`, as docker/Dockerfile does).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cmake -S "$root" -B "$root/build" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$root/build" -j "$(nproc)" "$@"
