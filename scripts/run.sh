#!/usr/bin/env bash
# Installs dependencies, builds in Release and starts the service on 127.0.0.1:8080.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/install-deps.sh"
"$root/scripts/build.sh"
exec "$root/build/gaitsynth" serve --host 127.0.0.1 --port "${GAITSYNTH_PORT:-8080}" --data "${GAITSYNTH_DATA:-$root/data}" "$@"
