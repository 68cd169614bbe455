#!/bin/bash
# Health check of the gaitsynth image: GET /healthz with bash's /dev/tcp (the slim image has no
# curl); exit 0 when the service answers HTTP 200, 1 otherwise (with the reason on stderr).
# Usage: healthcheck.sh [HOST [PORT]]   (default 127.0.0.1 and $GAITSYNTH_PORT, else 8080)
set -uo pipefail
host="${1:-127.0.0.1}"
port="${2:-${GAITSYNTH_PORT:-8080}}"
if ! exec 3<>"/dev/tcp/$host/$port"; then
  echo "healthcheck: cannot connect to $host:$port" >&2
  exit 1
fi
printf 'GET /healthz HTTP/1.1\r\nHost: %s:%s\r\nConnection: close\r\n\r\n' "$host" "$port" >&3
status=""
if ! IFS= read -r -t 5 status <&3; then
  echo "healthcheck: no answer from $host:$port within 5 s" >&2
  exit 1
fi
status="${status%$'\r'}"
exec 3<&-
case "$status" in
  "HTTP/1."?" 200"*) exit 0 ;;
esac
echo "healthcheck: $host:$port/healthz answered '$status'" >&2
exit 1
