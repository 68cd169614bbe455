#!/usr/bin/env bash
# Installs the Debian packages gaitsynth needs. Idempotent and non-interactive; the package lists
# live in scripts/ so that the Dockerfile and this script cannot drift apart:
#   scripts/packages.txt          build the binary (--build: the Dockerfile's build stage)
#   scripts/packages-test.txt     tests, benchmarks and tools, on top of the build list
#   scripts/packages-runtime.txt  run only: the slim stage of docker/Dockerfile (--runtime)
# Options:
#   (none)     build and test: packages.txt and packages-test.txt (what the README's scripts use)
#   --build    packages.txt only
#   --runtime  packages-runtime.txt only
#   --list     print the selected list (one package a line) and exit; installs nothing
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
lists=("$here/packages.txt" "$here/packages-test.txt")
print_only=0
for arg in "$@"; do
  case "$arg" in
    --build) lists=("$here/packages.txt") ;;
    --runtime) lists=("$here/packages-runtime.txt") ;;
    --list) print_only=1 ;;
    *) echo "install-deps.sh: unknown argument '$arg' (expected --build, --runtime, --list)" >&2; exit 2 ;;
  esac
done
mapfile -t wanted < <(cat "${lists[@]}" | grep -v '^\s*#' | awk 'NF {print $1}')
if ((print_only)); then
  printf '%s\n' "${wanted[@]}"
  exit 0
fi
missing=()
for pkg in "${wanted[@]}"; do
  dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || missing+=("$pkg")
done
if ((${#missing[@]})); then
  echo "installing: ${missing[*]}"
  sudo_cmd=""
  [ "$(id -u)" -eq 0 ] || sudo_cmd="sudo"
  export DEBIAN_FRONTEND=noninteractive
  $sudo_cmd apt-get update -qq
  $sudo_cmd apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
