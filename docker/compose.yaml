# gaitsynth as a compose service. From the repository root:
#
#   export GAITSYNTH_TOKEN="$(head -c 24 /dev/urandom | base64)"   # 8 to 256 printable characters
#   docker compose -f docker/compose.yaml up -d --build
#   curl -H "Authorization: Bearer $GAITSYNTH_TOKEN" http://127.0.0.1:8080/v1/robots/rabbit
#
# The port is published on the host's loopback only: put a reverse proxy in front of it
# (docker/README.md) or change "127.0.0.1:8080" below. Jobs and results live in the named volume
# gaitsynth-data; `docker compose down` keeps it, `down -v` deletes it.
name: gaitsynth

services:
  gaitsynth:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: gaitsynth:latest
    environment:
      # Required: compose refuses to start without it (the image refuses too).
      GAITSYNTH_TOKEN: ${GAITSYNTH_TOKEN:?set GAITSYNTH_TOKEN to 8 to 256 printable characters}
      GAITSYNTH_WORKERS: ${GAITSYNTH_WORKERS:-1}
      GAITSYNTH_QUEUE_LENGTH: ${GAITSYNTH_QUEUE_LENGTH:-64}
      GAITSYNTH_LOG_LEVEL: ${GAITSYNTH_LOG_LEVEL:-info}
    ports:
      - "127.0.0.1:${GAITSYNTH_PUBLISH_PORT:-8080}:8080"
    volumes:
      - gaitsynth-data:/data
    # Only the volume is writable; /tmp is a small tmpfs for SQLite's temporary files.
    read_only: true
    tmpfs:
      - /tmp:size=64m,mode=1777
    cap_drop:
      - ALL
    security_opt:
      - no-new-privileges:true
    init: true
    healthcheck:
      test: ["CMD", "/bin/bash", "/usr/local/bin/gaitsynth-healthcheck"]
      interval: 30s
      timeout: 5s
      retries: 3
      start_period: 15s
    # SIGTERM lets running jobs finish for --shutdown-grace (8 s by default), then re-queues them.
    stop_grace_period: 20s
    restart: unless-stopped

volumes:
  gaitsynth-data:
