#!/bin/bash
# Entry point of the gaitsynth image (docker/Dockerfile).
#
#   (no arguments) or only flags   gaitsynth serve [FLAGS]   the token is required
#   serve [FLAGS]                  the same
#   robot|evaluate|optimize|sweep|render ...   that command as given (no token involved)
#
# Inside the container the service listens on 0.0.0.0 (GAITSYNTH_HOST), so it refuses to start
# without a bearer token: GAITSYNTH_TOKEN, GAITSYNTH_TOKEN_FILE (a file holding it, e.g. a compose
# or swarm secret; read here and passed on as GAITSYNTH_TOKEN) or --token.
# Exit 2 (bad arguments, as every gaitsynth command) when it is missing.
set -euo pipefail

if (($#)) && [[ $1 != -* ]]; then
  if [[ $1 != serve ]]; then
    exec gaitsynth "$@"
  fi
  shift
fi

if [[ -n ${GAITSYNTH_TOKEN_FILE:-} ]]; then
  if [[ ! -r $GAITSYNTH_TOKEN_FILE ]]; then
    echo "gaitsynth-entrypoint: cannot read GAITSYNTH_TOKEN_FILE ($GAITSYNTH_TOKEN_FILE)" >&2
    exit 2
  fi
  token="$(<"$GAITSYNTH_TOKEN_FILE")"
  token="${token%$'\n'}"
  export GAITSYNTH_TOKEN="${token%$'\r'}"
  unset token
fi

# A --token given on the command line wins over the environment (as for every flag).
for arg in "$@"; do
  [[ $arg == -h || $arg == --help ]] && exec gaitsynth serve "$@"
done
token_given=0
[[ -n ${GAITSYNTH_TOKEN:-} ]] && token_given=1
args=("$@")
for ((i = 0; i < ${#args[@]}; i++)); do
  case "${args[i]}" in
    --token) token_given=0; [[ -n ${args[i + 1]:-} ]] && token_given=1 ;;
    --token=*) token_given=0; [[ -n ${args[i]#--token=} ]] && token_given=1 ;;
  esac
done
if ((!token_given)); then
  echo "gaitsynth-entrypoint: refusing to start without a token: the container listens on" \
    "${GAITSYNTH_HOST:-0.0.0.0}; set GAITSYNTH_TOKEN (8 to 256 printable characters)," \
    "GAITSYNTH_TOKEN_FILE or --token" >&2
  exit 2
fi

exec gaitsynth serve "$@"
