#!/usr/bin/env bash
# End-to-end test of the web front-end (web/) in a real browser: `npm ci` in tests/web (pins
# playwright-core), then tests/web/e2e.mjs starts the real `gaitsynth serve` on a free loopback port
# with a temporary data directory and drives Debian's headless Chromium through the page.
# Registered with CTest by CMakeLists.txt:  bash tests/scripts/web.sh <gaitsynth-binary> <source-dir>
# On failure, screenshots, the page's HTML and the server log are kept in <build>/web-artifacts/.
# Skips (exit 0, with a message) when node or npm is missing or node is older than 20.
set -euo pipefail

if (($# != 2)); then
  echo "usage: bash tests/scripts/web.sh <gaitsynth-binary> <source-dir>" >&2
  exit 2
fi
bin="$(realpath "$1")"
src="$(realpath "$2")"
build="$(dirname "$bin")"
artifacts="$build/web-artifacts"
chromium="${CHROMIUM:-/usr/bin/chromium}"

[ -x "$bin" ] || { echo "web.sh: $bin is not an executable" >&2; exit 2; }
if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then
  echo "web.sh: SKIPPED: node and npm are needed for the browser test (playwright-core) and are not installed"
  exit 0
fi
node_major="$(node -p 'process.versions.node.split(".")[0]')"
if ((node_major < 20)); then
  echo "web.sh: SKIPPED: playwright-core needs node 20 or newer, this is node $(node --version)"
  exit 0
fi
if [ ! -x "$chromium" ]; then
  echo "web.sh: $chromium not found: install Debian's chromium package (scripts/packages.txt lists it)" >&2
  exit 1
fi

# Dependencies exactly as locked; skipped when node_modules already holds this lock file.
cd "$src/tests/web"
stamp="node_modules/.gaitsynth-lock.sha256"
want="$(sha256sum package-lock.json | cut -d' ' -f1)"
if [ "$(cat "$stamp" 2>/dev/null)" != "$want" ] || [ ! -d node_modules/playwright-core ]; then
  npm ci --no-audit --no-fund --loglevel=error
  echo "$want" > "$stamp"
fi

work="$(mktemp -d "${TMPDIR:-/tmp}/gaitsynth-web.XXXXXX")"
cleanup() {
  # a server the test script left behind (it normally stops it itself)
  if [ -f "$work/server.pid" ]; then
    pid="$(cat "$work/server.pid")"
    if kill -0 "$pid" 2>/dev/null; then
      kill -TERM "$pid" 2>/dev/null || true
      for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
      kill -KILL "$pid" 2>/dev/null || true
    fi
  fi
  rm -rf "$work"
}
trap cleanup EXIT
rm -rf "$artifacts"

status=0
GAITSYNTH_BINARY="$bin" GAITSYNTH_SOURCE="$src" GAITSYNTH_WORK="$work" GAITSYNTH_ARTIFACTS="$artifacts" \
  CHROMIUM="$chromium" timeout --kill-after=10 300 node "$src/tests/web/e2e.mjs" || status=$?
# the Study panel (tests/web/study.mjs), on a server of its own
GAITSYNTH_BINARY="$bin" GAITSYNTH_SOURCE="$src" GAITSYNTH_WORK="$work" GAITSYNTH_ARTIFACTS="$artifacts" \
  CHROMIUM="$chromium" timeout --kill-after=10 200 node "$src/tests/web/study.mjs" || status=$?
if ((status != 0)); then
  echo "web.sh: FAILED (exit $status); artefacts in $artifacts" >&2
  exit 1
fi
