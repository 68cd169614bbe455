#!/usr/bin/env bash
# Installs every Debian package gaitsynth needs to build, test and run.
# Idempotent and non-interactive; the package lists live in scripts/ so that the Dockerfile and
# this script cannot drift apart:
#   scripts/packages.txt          build, test and run (the default; what the README's scripts use)
#   scripts/packages-runtime.txt  run only: the slim stage of docker/Dockerfile (--runtime)
# Options:
#   --runtime  install the runtime list instead of the full one
#   --list     print the selected list (one package a line) and exit; installs nothing
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
list="$here/packages.txt"
print_only=0
for arg in "$@"; do
  case "$arg" in
    --runtime) list="$here/packages-runtime.txt" ;;
    --list) print_only=1 ;;
    *) echo "install-deps.sh: unknown argument '$arg' (expected --runtime, --list)" >&2; exit 2 ;;
  esac
done
mapfile -t wanted < <(grep -v '^\s*#' "$list" | awk 'NF {print $1}')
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
