#!/usr/bin/env bash
# The Debian packages that provide the shared libraries of a binary: `ldd`, then `dpkg -S` on each
# library. Use it to update scripts/packages-runtime.txt when a dependency changes; the deploy
# test (tests/scripts/deploy.sh) uses it to check that list.
#
#   scripts/runtime-packages.sh build/gaitsynth              # the packages, sorted, one a line
#   scripts/runtime-packages.sh --libraries build/gaitsynth  # "package library" per library
#
# Exits 1 naming the library when ldd cannot resolve one or no installed package owns it.
set -euo pipefail
mode=packages
if [[ ${1:-} == --libraries ]]; then
  mode=libraries
  shift
fi
if (($# != 1)); then
  echo "usage: runtime-packages.sh [--libraries] BINARY" >&2
  exit 2
fi
binary="$1"

# The candidate paths of a library, in order: as ldd gives it, its target, and both with /usr
# toggled (Debian 12 is merged-/usr: ldd may say /lib/... where dpkg recorded /usr/lib/...).
candidates_of() {
  local c
  for c in "$1" "$(readlink -f "$1")"; do
    echo "$c"
    case "$c" in
      /usr/*) echo "${c#/usr}" ;;
      *) echo "/usr$c" ;;
    esac
  done
}

if ! ldd_out="$(ldd "$binary" 2>&1)"; then
  echo "runtime-packages.sh: ldd $binary failed: $ldd_out" >&2
  exit 1
fi
status=0
libs=()
while read -r line; do
  case "$line" in
    *"=> not found"*)
      echo "runtime-packages.sh: ldd cannot find ${line%% *} (needed by $binary)" >&2
      status=1 ;;
    *"=> /"*) lib="${line#*=> }"; libs+=("${lib%% (*}") ;;
    /*) libs+=("${line%% (*}") ;;
    *) ;;  # linux-vdso.so.1 and the like: provided by the kernel
  esac
done <<<"$ldd_out"

# One dpkg-query for every candidate ("pkg:arch: /path" or "pkg1, pkg2: /path" per line found).
declare -A owner
mapfile -t all < <(for lib in "${libs[@]}"; do candidates_of "$lib"; done | sort -u)
if ((${#all[@]})); then
  while IFS= read -r out; do
    [[ $out == "diversion by"* || $out != *": /"* ]] && continue
    path="/${out#*: /}"
    pkg="${out%%: /*}"
    pkg="${pkg%%,*}"
    owner[$path]="${pkg%%:*}"
  done < <(dpkg-query -S "${all[@]}" 2>/dev/null)
fi
pairs=()
for lib in "${libs[@]}"; do
  pkg=""
  while read -r c; do
    [[ -n ${owner[$c]:-} ]] && { pkg="${owner[$c]}"; break; }
  done < <(candidates_of "$lib")
  if [[ -n $pkg ]]; then
    pairs+=("$pkg $lib")
  else
    echo "runtime-packages.sh: no installed Debian package owns $lib (needed by $binary)" >&2
    status=1
  fi
done

if [[ $mode == libraries ]]; then
  printf '%s\n' "${pairs[@]}"
else
  printf '%s\n' "${pairs[@]}" | awk '{print $1}' | sort -u
fi
exit "$status"
