#!/usr/bin/env bash
# Deployment checks that need no Docker engine (docker/README.md). Registered with CTest by CMakeLists.txt:
#   bash tests/scripts/deploy.sh <gaitsynth-binary> <source-dir>
#
# 1. docker/Dockerfile installs exactly the lists of scripts/install-deps.sh: the build stage
#    scripts/packages.txt (`install-deps.sh --build --list`, never the test tools), the runtime stage scripts/packages-runtime.txt
#    (`install-deps.sh --runtime --list`); plus the image's other rules (Debian 12, non-root USER,
#    VOLUME, EXPOSE, HEALTHCHECK, token, apt lists removed...), docker/compose.yaml, and the
#    configuration table of docker/README.md against `gaitsynth serve --help`.
# 2. Every shared library `ldd` reports for the binaries (gaitsynth, gaitsynth-service) comes from a package of the runtime list
#    (dpkg -S, scripts/runtime-packages.sh); every other package of the list says why it is there.
# 3. The runtime stage without Docker: a root holding only the files of the runtime packages (and
#    what they depend on, as apt would install them) plus what the final stage COPYs, all of it
#    read-only but the data volume; the image's ENTRYPOINT and ENV run `gaitsynth serve` there as
#    the image's USER (unshare + setpriv, util-linux); the image's HEALTHCHECK must pass, a job must
#    run and render, the server must write its database in the data directory and nothing
#    elsewhere, and stop with exit code 0 on SIGTERM; without a token the entrypoint must refuse;
#    `render --backend egl` must draw (the packages loaded at run time, which ldd cannot see).
#    Needs root; skipped with a message when not root or when `gaitsynth serve --help` fails.
set -uo pipefail
export LC_ALL=C

pass() { printf 'ok    %s\n' "$*"; }
fail() { printf 'FAIL  %s\n' "$*"; failures=$((failures + 1)); }
info() { printf '      %s\n' "$*"; }
section() { printf '\n== %s\n' "$*"; }
failures=0

# ---------------------------------------------------------------------------------------------
# Dockerfile parsing: one line per instruction, "stage<TAB>INSTRUCTION<TAB>arguments" (stage 1 is
# the first FROM), continuation lines joined, comments dropped, runs of blanks squeezed.
parse_dockerfile() {
  awk '
    { sub(/\r$/, "") }
    /^[ \t]*(#|$)/ { next }
    {
      line = $0
      if (match(line, /\\[ \t]*$/)) { buf = buf substr(line, 1, RSTART - 1) " "; cont = 1; next }
      buf = buf line; cont = 0
      gsub(/[ \t]+/, " ", buf); sub(/^ /, "", buf); sub(/ $/, "", buf)
      n = index(buf " ", " ")
      instr = toupper(substr(buf, 1, n - 1)); args = substr(buf, n + 1)
      if (instr == "FROM") stage++
      print stage "\t" instr "\t" args
      buf = ""
    }' "$1"
}

# The words of a JSON array of plain strings (["a", "b"]), one a line; fails on anything else.
json_words() {
  local text="$1"
  [[ $text =~ ^\[.*\]$ ]] || return 1
  text="${text#[}"
  text="${text%]}"
  local rest="$text" word
  while [[ $rest =~ ^[[:space:]]*\"([^\"\\]*)\"[[:space:]]*(,(.*))?$ ]]; do
    word="${BASH_REMATCH[1]}"
    printf '%s\n' "$word"
    rest="${BASH_REMATCH[3]}"
    [[ -z ${BASH_REMATCH[2]} ]] && return 0
  done
  [[ -z ${rest//[[:space:]]/} ]]
}

# Packages installed by one shell command line of a RUN: the lists of install-deps.sh calls
# ("@full" / "@build" / "@runtime") and the names given to apt-get/apt install.
packages_of_run() {
  local cmd words i j
  while IFS= read -r cmd; do
    read -ra words <<<"$cmd"
    for ((i = 0; i < ${#words[@]}; i++)); do
      if [[ ${words[i]} =~ (^|/)install-deps\.sh$ ]]; then
        local which=full list=0
        for ((j = i + 1; j < ${#words[@]}; j++)); do
          [[ ${words[j]} == --runtime ]] && which=runtime
          [[ ${words[j]} == --build ]] && which=build
          [[ ${words[j]} == --list ]] && list=1
        done
        ((list)) || echo "@$which"
        break
      fi
      if [[ ${words[i]} =~ ^(apt-get|apt|aptitude)$ ]]; then
        local install=0 w
        for w in "${words[@]:i+1}"; do
          if ((install)); then
            [[ $w == -* ]] || echo "$w"
          elif [[ $w == install ]]; then
            install=1
          fi
        done
        break
      fi
    done
  done < <(sed -E 's/(&&|\|\||;|\|)/\n/g' <<<"$1")
}

# Is a path of the build context brought in by one of the COPY sources given (no --from)?
copied_by() {
  local path="$1" s
  shift
  for s in "$@"; do
    s="${s#./}"
    s="${s%/}"
    [[ -z $s || $s == . || $s == "$path" || $path == "$s"/* ]] && return 0
  done
  return 1
}

# ---------------------------------------------------------------------------------------------
# The Depends/Pre-Depends closure of some installed packages, as `apt-get install
# --no-install-recommends` would install it: for "a | b" the first alternative installed here,
# virtual names through the Provides of installed packages. Prints the packages, sorted.
dependency_closure() {
  local -A status deps provider seen
  local pkg st prov dep p
  while IFS=$'\x1f' read -r st pkg prov dep; do
    [[ $st == ii ]] || continue
    status[$pkg]=1
    deps[$pkg]="$dep"
    IFS=',' read -ra ps <<<"$prov"
    for p in "${ps[@]}"; do
      p="${p%%(*}"
      p="${p// /}"
      [[ -n $p && -z ${provider[$p]:-} ]] && provider[$p]="$pkg"
    done
  done < <(dpkg-query -W -f=$'${db:Status-Abbrev}\x1f${Package}\x1f${Provides}\x1f${Pre-Depends},${Depends}\n' |
    sed -E 's/^(..) */\1/')
  local queue=("$@") groups alts a chosen g
  while ((${#queue[@]})); do
    pkg="${queue[0]}"
    queue=("${queue[@]:1}")
    [[ -n ${seen[$pkg]:-} ]] && continue
    if [[ -z ${status[$pkg]:-} ]]; then
      echo "dependency_closure: $pkg is not installed here" >&2
      return 1
    fi
    seen[$pkg]=1
    IFS=',' read -ra groups <<<"${deps[$pkg]}"
    for g in "${groups[@]}"; do
      [[ -z ${g//[[:space:]]/} ]] && continue
      IFS='|' read -ra alts <<<"$g"
      chosen=""
      for a in "${alts[@]}"; do
        a="${a%%(*}"
        a="${a//[[:space:]]/}"
        a="${a%%:*}"
        if [[ -n ${status[$a]:-} ]]; then chosen="$a"; break; fi
        if [[ -n ${provider[$a]:-} ]]; then chosen="${provider[$a]}"; break; fi
      done
      if [[ -z $chosen ]]; then
        echo "dependency_closure: nothing installed here satisfies '$g' (a dependency of $pkg)" >&2
        return 1
      fi
      queue+=("$chosen")
    done
  done
  printf '%s\n' "${!seen[@]}" | sort
}

# A free TCP port on the loopback interface (none listening on it, per /proc/net/tcp{,6}).
free_port() {
  local used port hex
  used=" $(awk 'NR > 1 {split($2, a, ":"); print a[2]}' /proc/net/tcp /proc/net/tcp6 2>/dev/null | tr '\n' ' ') "
  for _ in $(seq 100); do
    port=$((20000 + RANDOM % 40000))
    printf -v hex '%04X' "$port"
    [[ $used == *" $hex "* ]] || { echo "$port"; return 0; }
  done
  return 1
}

# http METHOD PATH [BODY] [TOKEN]: one request to 127.0.0.1:$port with bash's /dev/tcp; sets
# $status and writes $work/headers and $work/body.
http() {
  local method="$1" path="$2" body="${3:-}" token="${4:-}" fd line n=0
  status=""
  : >"$work/headers"
  : >"$work/body"
  exec {fd}<>"/dev/tcp/127.0.0.1/$port" || return 1
  {
    printf '%s %s HTTP/1.1\r\nHost: 127.0.0.1:%s\r\nConnection: close\r\n' "$method" "$path" "$port"
    if [[ -n $token ]]; then printf 'Authorization: Bearer %s\r\n' "$token"; fi
    if [[ -n $body ]]; then printf 'Content-Type: application/json\r\nContent-Length: %s\r\n' "${#body}"; fi
    printf '\r\n%s' "$body"
  } >&"$fd"
  timeout 60 cat <&"$fd" >"$work/response"
  exec {fd}>&-
  while IFS= read -r line; do
    n=$((n + ${#line} + 1))
    line="${line%$'\r'}"
    [[ -z $line ]] && break
    printf '%s\n' "$line" >>"$work/headers"
  done <"$work/response"
  tail -c +$((n + 1)) "$work/response" >"$work/body"
  status="$(head -n1 "$work/headers" | cut -d' ' -f2)"
}
header() { grep -i "^$1:" "$work/headers" | head -n1 | cut -d: -f2- | sed 's/^ *//'; }

# ---------------------------------------------------------------------------------------------
# Part 3, inside a private mount namespace (this script runs itself under `unshare --mount`).
in_namespace() {
  work="$1"
  # shellcheck disable=SC1091
  source "$work/state.sh"
  set -u
  mount --make-rprivate / || { fail "mount --make-rprivate /"; return; }
  mount --bind "$root" "$root"
  local d
  for d in dev proc sys; do mount --rbind "/$d" "$root/$d"; done
  # Every mount of the new root read-only, each keeping its own flags (nosuid, nodev...).
  local mp opts
  while read -r mp opts; do
    opts="$(sed -E 's/(^|,)rw(,|$)/\1ro\2/' <<<"$opts")"
    mount -o "remount,bind,$opts" "$mp" 2>/dev/null || mount -o remount,bind,ro "$mp" ||
      fail "cannot make $mp read-only"
  done < <(awk -v r="$root" '$5 == r || index($5, r "/") == 1 {print $5, $6}' /proc/self/mountinfo)
  # The volume: the only writable place.
  mount --bind "$data" "$root$volume"
  local writable
  writable="$(awk -v r="$root" '$5 == r || index($5, r "/") == 1 {opt[$5] = $6} END {
      for (m in opt) if (opt[m] !~ /(^|,)ro(,|$)/) print substr(m, length(r) + 1) }' /proc/self/mountinfo)"
  if [[ $writable == "$volume" ]]; then
    pass "sandbox: every mount of the root is read-only except the volume $volume"
  else
    fail "sandbox: writable mounts besides the volume: $(tr '\n' ' ' <<<"$writable")"
  fi

  # As `docker run`: the image's ENV, then -e overrides; the image's USER; WORKDIR; no privileges.
  # sandbox_command [VAR=value...] PROGRAM ARGS...: sets the array $sbx to the command line.
  local -a base_env=(PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin HOME=/nonexistent)
  sandbox_command() {
    local -a extra=()
    while [[ ${1:-} == *=* ]]; do extra+=("$1"); shift; done
    sbx=(env -i "${base_env[@]}" "${image_env[@]}" "${extra[@]}"
      "$setpriv_bin" --no-new-privs --
      "$unshare_bin" --root="$root" --wd="$workdir" --setgid="$gid" --setuid="$uid" -- "$@")
  }
  sandbox() { sandbox_command "$@"; "${sbx[@]}"; }
  local -a run_env=(GAITSYNTH_HOST=127.0.0.1 "GAITSYNTH_PORT=$port" GAITSYNTH_TOKEN_FILE=/run/secrets/gaitsynth_token)

  # env, setpriv and unshare exec one another, the entrypoint execs gaitsynth: $! is the server.
  sandbox_command "${run_env[@]}" "${entrypoint[@]}" "${cmd[@]}"
  "${sbx[@]}" >"$work/server.log" 2>&1 &
  local pid=$!
  server_pid=$pid
  trap 'kill -KILL "$server_pid" 2>/dev/null' EXIT
  trap 'exit 143' TERM INT
  info "started: ${entrypoint[*]} ${cmd[*]} (pid $pid, uid $uid, port $port; the image's ENV," \
    "GAITSYNTH_HOST=127.0.0.1 GAITSYNTH_PORT=$port GAITSYNTH_TOKEN_FILE=/run/secrets/gaitsynth_token)"

  local healthy=0 t
  for ((t = 0; t < 120; t++)); do
    if ! kill -0 "$pid" 2>/dev/null; then break; fi
    if sandbox "GAITSYNTH_PORT=$port" "${healthcheck[@]}" 2>"$work/health.err"; then
      healthy=1
      break
    fi
    sleep 0.5
  done
  if ((!healthy)); then
    fail "the image's HEALTHCHECK (${healthcheck[*]}) never passed; last: $(cat "$work/health.err")"
    info "server log:"
    sed 's/^/        /' "$work/server.log" | tail -n 30
    kill -KILL "$pid" 2>/dev/null
    wait "$pid" 2>/dev/null
    server_pid=""
    return
  fi
  pass "the image's HEALTHCHECK (${healthcheck[*]}) passes, run as uid $uid in the sandbox"

  # The process: the image's user, no capabilities, no new privileges, in the new root.
  local uids caps nnp proc_root
  uids="$(awk '/^Uid:/ {print $2, $3, $4, $5}' "/proc/$pid/status")"
  caps="$(awk '/^CapEff:/ {print $2}' "/proc/$pid/status")"
  nnp="$(awk '/^NoNewPrivs:/ {print $2}' "/proc/$pid/status")"
  proc_root="$(readlink "/proc/$pid/root")"
  if [[ $uids == "$uid $uid $uid $uid" && $caps =~ ^0+$ && $nnp == 1 && $proc_root == "$root" &&
        $(readlink "/proc/$pid/exe") == "$root/usr/local/bin/gaitsynth-service" ]]; then
    pass "server process: $(tr '\0' ' ' <"/proc/$pid/cmdline")— uid $uid, no capabilities, no_new_privs"
  else
    fail "server process: uids '$uids', CapEff $caps, NoNewPrivs $nnp, root $proc_root," \
      "exe $(readlink "/proc/$pid/exe")"
  fi

  http GET /healthz
  [[ $status == 200 ]] && pass "GET /healthz: 200" || fail "GET /healthz: '$status'"
  http GET /
  [[ $status == 200 ]] && pass "GET /: 200 (the front-end, from GAITSYNTH_WEB)" ||
    fail "GET /: '$status' (is the web/ directory copied and GAITSYNTH_WEB set?)"
  http GET /v1/robots/rabbit
  [[ $status == 401 ]] && pass "GET /v1/robots/rabbit without the token: 401" ||
    fail "GET /v1/robots/rabbit without the token: '$status', expected 401"
  http GET /v1/robots/rabbit "" "$token"
  [[ $status == 200 ]] && pass "GET /v1/robots/rabbit with the token from GAITSYNTH_TOKEN_FILE: 200" ||
    fail "GET /v1/robots/rabbit with the token: '$status'"

  # A job, then a plot: SQLite writes in the volume, NLopt, and the renderer's run-time pieces
  # (Mesa's EGL vendor library and llvmpipe, the DejaVu font) inside the runtime root.
  http POST /v1/jobs '{"speed": 0.3}' "$token"
  local job
  job="$(header Location | tr -d '\r')"
  if [[ $status != 202 || -z $job ]]; then
    fail "POST /v1/jobs: '$status' $(head -c 300 "$work/body")"
  else
    local done=0
    for ((t = 0; t < 480; t++)); do
      http GET "$job/result" "" "$token"
      [[ $status == 200 ]] && { done=1; break; }
      http GET "$job" "" "$token"
      if grep -Eq '"status": *"(failed|cancelled)"' "$work/body"; then break; fi
      sleep 0.5
    done
    if ((done)); then
      pass "POST /v1/jobs {\"speed\": 0.3}: $job succeeded"
      http GET "$job/plots/alpha.png" "" "$token"
      if [[ $status == 200 && $(head -c 8 "$work/body" | od -An -tx1 | tr -d ' \n') == 89504e470d0a1a0a ]]; then
        pass "GET $job/plots/alpha.png: 200, a PNG of $(wc -c <"$work/body") bytes (rendered in the runtime root)"
      else
        fail "GET $job/plots/alpha.png: '$status' $(head -c 300 "$work/body") — a package the renderer" \
          "loads at run time may be missing from scripts/packages-runtime.txt"
      fi
    else
      fail "job $job did not succeed: $(head -c 400 "$work/body")"
    fi
  fi

  # Only the volume is writable for the image's user.
  local probe
  probe="$(sandbox /bin/bash -c 'for d in / /tmp /var/tmp /run /dev/shm /etc /usr/local/bin "$GAITSYNTH_WEB" "$PWD" "$1"; do
      if { : >"$d/.deploy-probe"; } 2>/dev/null; then echo "$d"; fi; done' probe "$volume" | sort -u)"
  rm -f "$data/.deploy-probe"
  if [[ $probe == "$volume" ]]; then
    pass "as uid $uid only $volume is writable (/, /tmp, /var/tmp, /run, /dev/shm, /etc, /usr/local/bin, the web and working directories are not)"
  else
    fail "writable for uid $uid: $(tr '\n' ' ' <<<"$probe")(expected only $volume)"
  fi

  # docker stop: SIGTERM, exit code 0.
  kill -TERM "$pid"
  (sleep 40 && kill -KILL "$pid" 2>/dev/null) &
  local watchdog=$! rc
  wait "$pid"
  rc=$?
  server_pid=""
  kill "$watchdog" 2>/dev/null
  if ((rc == 0)); then
    pass "SIGTERM: the server stopped with exit code 0"
  else
    fail "SIGTERM: exit code $rc"
    sed 's/^/        /' "$work/server.log" | tail -n 20
  fi
  if grep -q '"level": *"\(error\|critical\)"\|"level":"\(error\|critical\)"' "$work/server.log"; then
    fail "the server logged errors:"
    grep '"error"\|"critical"' "$work/server.log" | head -n 5 | sed 's/^/        /'
  fi

  # Without a token the entrypoint refuses to start (exit 2), whatever the host setting.
  local out
  sandbox_command GAITSYNTH_HOST=127.0.0.1 "GAITSYNTH_PORT=$port" "${entrypoint[@]}" "${cmd[@]}"
  out="$(timeout 30 "${sbx[@]}" 2>&1)"
  rc=$?
  if ((rc == 2)) && grep -qi token <<<"$out"; then
    pass "without a token the entrypoint refuses to start: exit 2, \"$(head -n1 <<<"$out" | cut -c1-90)...\""
  else
    fail "without a token: exit code $rc, output: $out"
  fi
  # Other commands pass through the entrypoint (docker run IMAGE robot).
  out="$(sandbox "${entrypoint[@]}" robot 2>&1)"
  rc=$?
  if ((rc == 0)) && grep -q 'gaitsynth.robot/1' <<<"$out"; then
    pass "docker run IMAGE robot: the entrypoint runs \`gaitsynth robot\` (exit 0)"
  else
    fail "entrypoint robot: exit $rc: $(head -c 300 <<<"$out")"
  fi
  # The command line's EGL backend (render --backend egl): Mesa's EGL vendor library and llvmpipe,
  # which nothing links. A scratch /tmp, as `docker run --tmpfs /tmp` would give.
  mkdir -p "$work/scratch"
  chown "$uid:$gid" "$work/scratch"
  mount --bind "$work/scratch" "$root/tmp"
  out="$(sandbox "${entrypoint[@]}" optimize --speed 0.3 --trajectory /tmp/t.json 2>&1 &&
    sandbox "${entrypoint[@]}" render --backend egl --trajectory /tmp/t.json --plot alpha --png /tmp/alpha.png 2>&1)"
  rc=$?
  if ((rc == 0)) && [[ $(head -c 8 "$work/scratch/alpha.png" 2>/dev/null | od -An -tx1 | tr -d ' \n') == 89504e470d0a1a0a ]]; then
    pass "docker run IMAGE render --backend egl: a PNG (EGL surfaceless, llvmpipe, in the runtime root)"
  else
    fail "render --backend egl in the runtime root: exit $rc: $(tail -c 300 <<<"$out") — a package loaded at" \
      "run time may be missing from scripts/packages-runtime.txt"
  fi
  umount "$root/tmp"
}

if [[ ${1:-} == --in-namespace ]]; then
  in_namespace "$2"
  echo "$failures" >"$2/namespace-failures"
  exit $((failures > 0))
fi

# ---------------------------------------------------------------------------------------------
if (($# != 2)); then
  echo "usage: bash tests/scripts/deploy.sh <gaitsynth-binary> <source-dir>" >&2
  exit 2
fi
binary="$(readlink -f "$1")"
src="$(readlink -f "$2")"
[[ -x $binary ]] || { echo "deploy.sh: $binary is not an executable" >&2; exit 2; }
dockerfile="$src/docker/Dockerfile"
compose="$src/docker/compose.yaml"
readme="$src/docker/README.md"
install_deps="$src/scripts/install-deps.sh"
for f in "$dockerfile" "$compose" "$readme" "$install_deps" "$src/scripts/runtime-packages.sh"; do
  [[ -f $f ]] || { echo "FAIL  missing $f"; exit 1; }
done
# The runtime root is run from here: not on a noexec /tmp.
tmp_base="${TMPDIR:-/tmp}"
if [[ ,$(findmnt -n -o OPTIONS --target "$tmp_base" 2>/dev/null), == *,noexec,* ]]; then tmp_base="$(dirname "$binary")"; fi
work="$(mktemp -d "$tmp_base/gaitsynth-deploy.XXXXXX")"
chmod 755 "$work"
cleanup() { rm -rf --one-file-system "$work"; }
trap cleanup EXIT
trap 'exit 143' TERM INT

mapfile -t full_list < <(bash "$install_deps" --list)
mapfile -t build_list < <(bash "$install_deps" --build --list)
mapfile -t runtime_list < <(bash "$install_deps" --runtime --list)
((${#full_list[@]} > 0 && ${#runtime_list[@]} > 0)) || { echo "FAIL  install-deps.sh --list gave nothing"; exit 1; }

# ================================================================================================
section "1. docker/Dockerfile against scripts/install-deps.sh"
mapfile -t instructions < <(parse_dockerfile "$dockerfile")
declare -A stage_name stage_pkgs stage_copies stage_workdir
stages=0
for ins in "${instructions[@]}"; do
  IFS=$'\t' read -r s instr args <<<"$ins"
  ((s > stages)) && stages=$s
done
((stages >= 2)) && pass "multi-stage: $stages stages" || fail "expected a multi-stage build, found $stages stage(s)"
final=$stages

declare -a image_env=() entrypoint=() cmd=() healthcheck=() final_copies=()
user="" volume="" expose="" shell_pipefail=() build_runs=0 final_runs=""
for ins in "${instructions[@]}"; do
  IFS=$'\t' read -r s instr args <<<"$ins"
  case "$instr" in
    FROM)
      read -r image _as name <<<"$args"
      stage_name[$s]="${name:-$s}"
      if [[ $image =~ ^debian:(bookworm|12)(-slim|\.[0-9]+(-slim)?)?(@sha256:[0-9a-f]{64})?$ ]]; then
        pass "stage $s (${stage_name[$s]}): FROM $image (Debian 12)"
      else
        fail "stage $s: FROM $image is not a tagged Debian 12 (bookworm) image"
      fi ;;
    ADD) fail "ADD $args: use COPY (hadolint DL3020)" ;;
    SHELL) [[ $args == *pipefail* ]] && shell_pipefail[$s]=1 ;;
    WORKDIR)
      [[ $args == /* ]] || fail "WORKDIR $args: use an absolute path (DL3000)"
      stage_workdir[$s]="$args" ;;
    COPY)
      read -ra words <<<"$args"
      [[ ${words[0]} == \[* ]] && { fail "COPY $args: the JSON form is not understood by this test"; continue; }
      from=""
      while [[ ${words[0]} == --* ]]; do
        [[ ${words[0]} == --from=* ]] && from="${words[0]#--from=}"
        [[ ${words[0]} == --chown=* || ${words[0]} == --chmod=* ]] &&
          fail "COPY ${words[0]}: needs BuildKit; this image keeps the legacy builder working"
        words=("${words[@]:1}")
      done
      if [[ -z $from ]]; then
        for w in "${words[@]:0:${#words[@]}-1}"; do
          [[ -e $src/$w ]] || fail "COPY $w: no such file in the build context ($src)"
        done
        stage_copies[$s]+="${words[*]:0:${#words[@]}-1} "
      fi
      ((s == final)) && final_copies+=("$from|${words[*]}") ;;
    RUN)
      [[ $args == *"<<"* ]] && fail "RUN with a heredoc is not understood by this test"
      [[ $args == *sudo* ]] && fail "RUN uses sudo (DL3004): $args"
      [[ $args =~ apt(-get)?\ (dist-)?upgrade ]] && fail "RUN upgrades packages (DL3005): $args"
      if [[ $args =~ (^|[^|])\|([^|]|$) && -z ${shell_pipefail[$s]:-} ]]; then
        fail "RUN with a pipe but no SHELL [..., \"-o\", \"pipefail\", ...] before it (DL4006)"
      fi
      pk="$(packages_of_run "$args")"
      if [[ -n $pk ]]; then
        stage_pkgs[$s]+="$pk"$'\n'
        [[ $args == *"rm -rf /var/lib/apt/lists"* ]] ||
          fail "stage $s: a RUN installing packages does not remove /var/lib/apt/lists/* in the same layer (DL3009)"
        for want in $(grep '^@' <<<"$pk"); do
          listfile="scripts/packages.txt"
          [[ $want == @runtime ]] && listfile="scripts/packages-runtime.txt"
          [[ $want == @full ]] && fail "stage $s installs the test tools too (install-deps.sh without --build): the build stage needs --build"
          # shellcheck disable=SC2086
          if copied_by scripts/install-deps.sh ${stage_copies[$s]:-} && copied_by "$listfile" ${stage_copies[$s]:-}; then
            pass "stage $s: install-deps.sh and $listfile are copied in before they are used"
          else
            fail "stage $s: RUN install-deps.sh before COPY of scripts/install-deps.sh and $listfile"
          fi
        done
      fi
      if ((s != final)) && [[ $args =~ (^|[ /])scripts/build\.sh ]]; then build_runs=1; fi
      ((s == final)) && final_runs+="$args"$'\n' ;;
    ENV)
      if ((s == final)); then
        read -ra words <<<"$args"
        for w in "${words[@]}"; do
          if [[ $w != *=* ]]; then fail "ENV $args: use the KEY=value form"; break; fi
          k="${w%%=*}"; v="${w#*=}"; v="${v#\"}"; v="${v%\"}"
          image_env+=("$k=$v")
        done
      fi ;;
    USER) ((s == final)) && user="$args" ;;
    VOLUME) ((s == final)) && { volume="$(json_words "$args" 2>/dev/null | head -n1)"; [[ -n $volume ]] || volume="${args%% *}"; } ;;
    EXPOSE) ((s == final)) && expose="$args" ;;
    ENTRYPOINT) ((s == final)) && { mapfile -t entrypoint < <(json_words "$args") || true; [[ ${#entrypoint[@]} -gt 0 ]] || fail "ENTRYPOINT must use the JSON form (DL3025)"; } ;;
    CMD) ((s == final)) && { mapfile -t cmd < <(json_words "$args") || true; [[ ${#cmd[@]} -gt 0 ]] || fail "CMD must use the JSON form (DL3025)"; } ;;
    HEALTHCHECK)
      if ((s == final)); then
        hc="${args#*CMD }"
        mapfile -t healthcheck < <(json_words "$hc") || true
        [[ ${#healthcheck[@]} -gt 0 ]] || fail "HEALTHCHECK CMD must use the JSON form"
      fi ;;
  esac
done

# Packages: each stage against its list.
compare_sets() {  # label, expected list (newline), actual list (newline)
  local missing extra
  missing="$(comm -23 <(sort -u <<<"$2" | sed '/^$/d') <(sort -u <<<"$3" | sed '/^$/d') | tr '\n' ' ')"
  extra="$(comm -13 <(sort -u <<<"$2" | sed '/^$/d') <(sort -u <<<"$3" | sed '/^$/d') | tr '\n' ' ')"
  if [[ -z $missing && -z $extra ]]; then
    pass "$1: $(sort -u <<<"$3" | sed '/^$/d' | wc -l) packages, exactly the list"
  else
    [[ -n $missing ]] && fail "$1: not installed by the Dockerfile: $missing"
    [[ -n $extra ]] && fail "$1: installed by the Dockerfile but not in the list: $extra"
  fi
}
expand_pkgs() {  # the @full/@runtime markers replaced by the lists
  local line
  while IFS= read -r line; do
    case "$line" in
      @full) printf '%s\n' "${full_list[@]}" ;;
      @build) printf '%s\n' "${build_list[@]}" ;;
      @runtime) printf '%s\n' "${runtime_list[@]}" ;;
      "") ;;
      *) echo "$line" ;;
    esac
  done <<<"$1"
}
for ((s = 1; s <= stages; s++)); do
  got="$(expand_pkgs "${stage_pkgs[$s]:-}")"
  if ((s == final)); then
    compare_sets "runtime stage '${stage_name[$s]}' vs \`install-deps.sh --runtime --list\` (scripts/packages-runtime.txt)" \
      "$(printf '%s\n' "${runtime_list[@]}")" "$got"
  elif [[ -n $got ]]; then
    compare_sets "build stage '${stage_name[$s]}' vs \`install-deps.sh --build --list\` (scripts/packages.txt)" \
      "$(printf '%s\n' "${build_list[@]}")" "$got"
  fi
done
((build_runs)) && pass "the build stage builds with scripts/build.sh (as the README does)" ||
  fail "no build stage runs scripts/build.sh"

# The final stage's contract.
env_value() { local e; for e in "${image_env[@]}"; do [[ $e == "$1="* ]] && { echo "${e#*=}"; return; }; done; }
uid="${user%%:*}"
gid="${user#*:}"
[[ $user == *:* ]] || gid="$uid"
if [[ $uid =~ ^[0-9]+$ && $gid =~ ^[0-9]+$ && $uid != 0 ]]; then
  pass "USER $user: numeric and not root (DL3002)"
else
  fail "USER '$user': expected a numeric non-root uid:gid (runAsNonRoot can only check numbers)"
fi
if grep -Eq "useradd .*--uid $uid( |$)" <<<"$final_runs"; then pass "the runtime stage creates the user $uid"; else fail "no 'useradd --uid $uid' in the runtime stage"; fi
data_env="$(env_value GAITSYNTH_DATA)"
port_env="$(env_value GAITSYNTH_PORT)"
host_env="$(env_value GAITSYNTH_HOST)"
[[ -n $volume && $volume == "$data_env" ]] && pass "VOLUME $volume is GAITSYNTH_DATA" ||
  fail "VOLUME '$volume' should be the data directory GAITSYNTH_DATA='$data_env'"
if grep -Eq "(install -d -o $uid -g $gid [^&]*$volume|chown [^&]*$uid(:$gid)? [^&]*$volume)" <<<"$final_runs"; then
  pass "the volume directory is created owned by $uid:$gid (a new named volume inherits it)"
else
  fail "the runtime stage does not create $volume owned by $uid:$gid"
fi
[[ -n $port_env && " $expose " == *" $port_env "* || " $expose " == *" $port_env/tcp "* ]] &&
  pass "EXPOSE $expose is GAITSYNTH_PORT" || fail "EXPOSE '$expose' should include GAITSYNTH_PORT='$port_env'"
[[ $host_env == 0.0.0.0 ]] && pass "GAITSYNTH_HOST=0.0.0.0 inside the container" ||
  fail "GAITSYNTH_HOST='$host_env', expected 0.0.0.0"
[[ -n $(env_value GAITSYNTH_WEB) ]] && pass "GAITSYNTH_WEB=$(env_value GAITSYNTH_WEB) (the binary's default points into the build stage's source tree)" ||
  fail "GAITSYNTH_WEB is not set: the binary's default web/ is the build stage's source tree"
((${#healthcheck[@]})) && pass "HEALTHCHECK CMD ${healthcheck[*]}"
((${#entrypoint[@]})) && pass "ENTRYPOINT ${entrypoint[*]}; CMD ${cmd[*]:-(none)}"
if grep -qxE 'build/?' "$src/docker/Dockerfile.dockerignore" 2>/dev/null; then
  pass "docker/Dockerfile.dockerignore keeps build/ out of the context"
else
  fail "docker/Dockerfile.dockerignore should exclude build/ (a copied CMake cache breaks the build)"
fi

section "1b. docker/compose.yaml"
if grep -Eq 'dockerfile: *docker/Dockerfile' "$compose" && grep -Eq 'context: *\.\.' "$compose"; then
  pass "builds docker/Dockerfile with the repository as context"
else
  fail "compose.yaml should build context .. with dockerfile docker/Dockerfile"
fi
vol_line="$(grep -E "^ *- *[A-Za-z0-9_.-]+:$volume(:[a-z]+)? *$" "$compose" | head -n1)"
vol_name="$(sed -E "s/^ *- *([A-Za-z0-9_.-]+):.*/\1/" <<<"$vol_line")"
if [[ -n $vol_name ]] && awk -v v="$vol_name" '/^volumes:/ {top = 1; next} /^[^ #]/ {top = 0} top && $1 == v ":" {found = 1} END {exit !found}' "$compose"; then
  pass "named volume '$vol_name' mounted at $volume"
else
  fail "compose.yaml: no named volume (declared under the top-level volumes:) mounted at $volume"
fi
if grep -Eq '^ +healthcheck:' "$compose" && grep -Eq '^ +test: ' "$compose"; then
  pass "service health check: $(grep -E '^ +test: ' "$compose" | head -n1 | sed 's/^ *//')"
else
  fail "compose.yaml: the service has no healthcheck with a test"
fi
if grep -Eq 'GAITSYNTH_TOKEN(_FILE)?: *"?\$\{GAITSYNTH_TOKEN[A-Z_]*:\?' "$compose"; then
  pass "compose refuses to start without GAITSYNTH_TOKEN (\${GAITSYNTH_TOKEN:?...})"
else
  fail "compose.yaml should require the token: GAITSYNTH_TOKEN: \${GAITSYNTH_TOKEN:?message}"
fi

section "1c. the configuration table of docker/README.md against \`gaitsynth serve --help\`"
serve_ok=1
if ! "$binary" serve --help >"$work/serve-help" 2>&1; then
  serve_ok=0
  echo "SKIP  \`gaitsynth serve --help\` fails: the server is not in this binary; skipping 1c and part 3"
else
  # "  --flag TYPE (Env:NAME)" then the description line ending with "(default X)".
  awk '/^  --[a-z]/ {if (flag != "") print flag "\t" env "\t" def; flag = $1; env = ""; def = "";
         if (match($0, /\(Env:[A-Z0-9_]+\)/)) env = substr($0, RSTART + 5, RLENGTH - 6); next}
       flag != "" && /^      / {if (match($0, /\(default [^()]*\)$/)) def = substr($0, RSTART + 9, RLENGTH - 10)}
       END {if (flag != "") print flag "\t" env "\t" def}' "$work/serve-help" >"$work/options"
  n_ok=0
  while IFS=$'\t' read -r flag env def; do
    row="$(grep -F "| \`$flag\` |" "$readme" | head -n1)"
    if [[ -z $row ]]; then fail "docker/README.md has no row for $flag ($env)"; continue; fi
    IFS='|' read -r _ _ c_env c_def _ <<<"$row"
    c_env="$(sed 's/^ *`\{0,1\}//; s/`\{0,1\} *$//' <<<"$c_env")"
    c_def="$(sed 's/^ *//; s/ *$//' <<<"$c_def")"
    if [[ $c_env != "$env" ]]; then fail "docker/README.md: $flag has environment '$c_env', the binary says '$env'"; continue; fi
    if [[ -n $def && $c_def != "\`$def\`" ]]; then fail "docker/README.md: $flag default $c_def, the binary says $def"; continue; fi
    n_ok=$((n_ok + 1))
  done <"$work/options"
  for flag in $(grep -oE '^\| `--[a-z-]+`' "$readme" | sed 's/^| `//; s/`$//'); do
    grep -q "^$flag	" "$work/options" || fail "docker/README.md lists $flag, which \`gaitsynth serve\` does not have"
  done
  ((n_ok == $(wc -l <"$work/options"))) && pass "all $n_ok settings of \`gaitsynth serve --help\` are in the table, with their variable and default"
fi

# ================================================================================================
section "2. ldd of $binary against the runtime list"
declare -A in_runtime provided_by linked installed
for p in "${runtime_list[@]}"; do in_runtime[$p]=1; done
while IFS=$'\x1f' read -r p st prov; do
  [[ $st == ii* ]] && installed[$p]=1
  for v in $(sed -E 's/\([^)]*\)//g; s/,/ /g' <<<"$prov"); do provided_by[$v]="$p"; done
done < <(dpkg-query -W -f=$'${Package}\x1f${db:Status-Abbrev}\x1f${Provides}\n' "${runtime_list[@]}" 2>/dev/null)
# both binaries: gaitsynth, and gaitsynth-service beside it, to which it hands serve, worker,
# simulate and export (and which links the server's and MuJoCo's libraries)
: >"$work/libs"
for b in "$binary" "$(dirname "$binary")/gaitsynth-service"; do
  if ! bash "$src/scripts/runtime-packages.sh" --libraries "$b" >>"$work/libs" 2>"$work/libs.err"; then
    fail "scripts/runtime-packages.sh $b: $(cat "$work/libs.err")"
  fi
done
n_libs=0
while read -r pkg lib; do
  [[ -z $pkg ]] && continue
  n_libs=$((n_libs + 1))
  if [[ -n ${in_runtime[$pkg]:-} ]]; then
    linked[$pkg]=1
  elif [[ -n ${provided_by[$pkg]:-} ]]; then
    linked[${provided_by[$pkg]}]=1
  else
    fail "$lib (Debian package $pkg) is linked by the binary but $pkg is not in scripts/packages-runtime.txt"
  fi
done <"$work/libs"
missing_before=$failures
info "ldd: $n_libs libraries from $(awk '{print $1}' "$work/libs" | sort -u | wc -l) packages"
for p in "${runtime_list[@]}"; do
  [[ $p == *-dev ]] && fail "$p: a -dev package in the runtime list"
  if [[ -z ${installed[$p]:-} ]]; then
    fail "$p (runtime list) is not installed here: not a Debian 12 package name, or not what the build links?"
  fi
  if [[ -z ${linked[$p]:-} ]]; then
    why="$(awk -v p="$p" '$1 == p && $2 == "#" && $3 == "not" && $4 == "linked:" {
        sub(/^[^#]*#[ \t]*not linked:[ \t]*/, ""); print; exit}' "$src/scripts/packages-runtime.txt")"
    if [[ -n $why ]]; then
      info "$p: not linked — $why"
    else
      fail "$p is in the runtime list but no library of ldd comes from it: remove it, or say why with '# not linked: ...'"
    fi
  fi
done
((failures == missing_before)) && ((n_libs > 0)) &&
  pass "every library of ldd comes from a package of the runtime list (${#runtime_list[@]} packages)"

# ================================================================================================
section "3. the runtime stage without Docker: read-only root of the runtime packages, uid $uid"
if ((!serve_ok)); then
  echo "SKIP  \`gaitsynth serve --help\` fails (the server is not in this binary yet): part 3 not run"
elif (($(id -u) != 0)); then
  echo "SKIP  part 3 needs root (mount namespace, chroot, setuid); run the tests as root to check it"
elif ! [[ $uid =~ ^[0-9]+$ && $gid =~ ^[0-9]+$ && -n $volume && ${#entrypoint[@]} -gt 0 && ${#healthcheck[@]} -gt 0 ]]; then
  fail "part 3: the Dockerfile's USER, VOLUME, ENTRYPOINT or HEALTHCHECK could not be read (see part 1)"
else
  setpriv_bin="$(command -v setpriv)"
  unshare_bin="$(command -v unshare)"
  root="$work/root"
  data="$work/data"
  workdir="${stage_workdir[$final]:-/}"
  # What the image's ENTRYPOINT and HEALTHCHECK run, when the base image provides it (bash).
  base_pkgs=()
  for prog in "${entrypoint[0]}" "${healthcheck[0]}"; do
    owner="$(dpkg-query -S "$prog" 2>/dev/null | head -n1 | cut -d: -f1)"
    [[ -n $owner && " ${base_pkgs[*]} " != *" $owner "* ]] && base_pkgs+=("$owner")
  done
  if ! closure="$(dependency_closure "${runtime_list[@]}" "${base_pkgs[@]}")"; then
    fail "cannot compute what apt would install for the runtime list"
  else
    info "runtime root: the runtime list + ${base_pkgs[*]:-nothing} and their dependencies: $(wc -l <<<"$closure") packages"
    mkdir -p "$root/usr"
    for d in bin sbin lib lib32 lib64 libx32; do
      if [[ -L /$d ]]; then
        target="$(readlink "/$d")"
        mkdir -p "$root/${target#/}"
        ln -s "$target" "$root/$d"
      fi
    done
    # shellcheck disable=SC2086
    dpkg-query -L $closure | awk 'NF && $0 != "/." && !seen[$0]++' >"$work/files"
    tar -cf - --no-recursion -T "$work/files" 2>/dev/null | tar -xf - -C "$root" --keep-directory-symlink 2>"$work/tar.err"
    [[ -s $work/tar.err ]] && info "tar: $(head -n3 "$work/tar.err")"
    # The final stage's COPY instructions: from the build stage (its WORKDIR is this source
    # tree, its build/ the binary's directory) or from the build context (this source tree).
    for c in "${final_copies[@]}"; do
      from="${c%%|*}"
      read -ra words <<<"${c#*|}"
      dest="${words[-1]}"
      # Copied only for a RUN to use and delete (the package lists): not in the final image.
      if grep -Eq "rm -rf [^&;]*${dest%/}/?( |$)" <<<"$final_runs"; then continue; fi
      for s in "${words[@]:0:${#words[@]}-1}"; do
        if [[ -n $from ]]; then
          from_stage=""
          for ((t = 1; t <= stages; t++)); do [[ ${stage_name[$t]} == "$from" ]] && from_stage=$t; done
          wd="${stage_workdir[$from_stage]:-/}"
          rel="${s#"${wd%/}"/}"
          if [[ $rel == build/* ]]; then host="$(dirname "$binary")/${rel#build/}"; else host="$src/$rel"; fi
        else
          host="$src/${s#./}"
        fi
        if [[ -d $host ]]; then
          mkdir -p "$root$dest"
          cp -a "$host/." "$root$dest/"
        elif [[ $dest == */ ]]; then
          mkdir -p "$root$dest"
          cp -a "$host" "$root$dest"
        else
          mkdir -p "$root$(dirname "$dest")"
          cp -a "$host" "$root$dest"
        fi
        chown -R 0:0 "$root$dest"
      done
    done
    # What the RUN lines do that is not a package: the user, the volume, ld.so.cache.
    mkdir -p "$root/etc" "$root$workdir" "$root$volume" "$root/run/secrets"
    printf 'root:x:0:0:root:/root:/bin/bash\ngaitsynth:x:%s:%s::/nonexistent:/usr/sbin/nologin\n' "$uid" "$gid" >"$root/etc/passwd"
    printf 'root:x:0:\ngaitsynth:x:%s:\n' "$gid" >"$root/etc/group"
    echo 'include /etc/ld.so.conf.d/*.conf' >"$root/etc/ld.so.conf"
    ldconfig -r "$root"
    chown "$uid:$gid" "$root$volume"
    chmod 0750 "$root$volume"
    # The volume, and the token as a secret file (GAITSYNTH_TOKEN_FILE).
    mkdir -p "$data"
    chown "$uid:$gid" "$data"
    chmod 0750 "$data"
    token="deploy-$(od -An -N12 -tx1 /dev/urandom | tr -d ' \n')"
    printf '%s\n' "$token" >"$root/run/secrets/gaitsynth_token"
    chown "$uid:$gid" "$root/run/secrets/gaitsynth_token"
    chmod 0400 "$root/run/secrets/gaitsynth_token"
    info "root: $(du -sh "$root" | cut -f1), ${#final_copies[@]} COPY instructions, volume $volume <- $data"
    port="$(free_port)"
    touch "$work/marker"
    sleep 1
    declare -p root data volume workdir uid gid port token setpriv_bin unshare_bin \
      image_env entrypoint cmd healthcheck >"$work/state.sh"
    "$unshare_bin" --mount --propagation private --kill-child=TERM -- bash "${BASH_SOURCE[0]}" --in-namespace "$work"
    ns_rc=$?
    ns_failures="$(cat "$work/namespace-failures" 2>/dev/null || echo 1)"
    ((ns_rc == 0)) || failures=$((failures + (ns_failures > 0 ? ns_failures : 1)))

    # After the namespace is gone: what the server left in the volume, and nothing elsewhere.
    listing="$(cd "$data" && find . -mindepth 1 -printf '%P %u:%g %s\n' | sort)"
    info "data directory after the run: $(tr '\n' ';' <<<"$listing")"
    if [[ -f $data/gaitsynth.db ]]; then
      pass "the database is in the data directory: $(stat -c '%u:%g, %s bytes' "$data/gaitsynth.db")"
    else
      fail "no gaitsynth.db in the data directory"
    fi
    others="$(cd "$data" && find . -mindepth 1 ! -name 'gaitsynth.*' -printf '%P ')"
    foreign="$(cd "$data" && find . -mindepth 1 ! -uid "$uid" -printf '%P ')"
    [[ -z $others ]] && pass "nothing but gaitsynth.* in the data directory" || fail "unexpected files in the data directory: $others"
    [[ -z $foreign ]] && pass "every file of the data directory belongs to uid $uid" || fail "files not owned by $uid: $foreign"
    changed="$(find "$root" -xdev -newer "$work/marker" -printf '/%P ' 2>/dev/null | head -c 500)"
    [[ -z $changed ]] && pass "nothing changed in the root outside the volume" || fail "changed in the read-only root: $changed"
  fi
fi

echo
if ((failures)); then
  echo "deploy.sh: $failures check(s) failed"
  exit 1
fi
echo "deploy.sh: all checks passed"
