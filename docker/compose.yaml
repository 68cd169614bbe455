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

# --- scale-out profile (docs/scale-out.md): PostgreSQL 15, an API front end, N workers ----------
#
#   export GAITSYNTH_TOKEN=... GAITSYNTH_DB_PASSWORD="$(head -c 18 /dev/urandom | base64)"
#   docker compose -f docker/compose.yaml --profile scale-out up -d --build --scale worker=4 postgres api worker
#
# The API (published on loopback port 8081) runs no jobs itself (--workers 0); every worker
# container claims jobs from the PostgreSQL queue; `--scale worker=N` changes N at any time.
# A stopped worker hands its running jobs back (SIGTERM); a killed one loses them only until its
# lease expires.
  postgres:
    profiles: ["scale-out"]
    image: postgres:15
    environment:
      POSTGRES_USER: gaitsynth
      POSTGRES_DB: gaitsynth
      POSTGRES_PASSWORD: ${GAITSYNTH_DB_PASSWORD:?set GAITSYNTH_DB_PASSWORD for the scale-out profile}
    volumes:
      - gaitsynth-pg:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD", "pg_isready", "-U", "gaitsynth", "-d", "gaitsynth"]
      interval: 5s
      timeout: 3s
      retries: 10
    restart: unless-stopped

  api:
    profiles: ["scale-out"]
    image: gaitsynth:latest
    command: ["serve", "--workers", "0"]
    environment:
      GAITSYNTH_TOKEN: ${GAITSYNTH_TOKEN:?set GAITSYNTH_TOKEN to 8 to 256 printable characters}
      GAITSYNTH_STORE: postgresql://gaitsynth:${GAITSYNTH_DB_PASSWORD}@postgres:5432/gaitsynth
      GAITSYNTH_QUEUE_LENGTH: ${GAITSYNTH_QUEUE_LENGTH:-100000}
    ports:
      - "127.0.0.1:${GAITSYNTH_API_PORT:-8081}:8080"
    depends_on:
      postgres:
        condition: service_healthy
    read_only: true
    tmpfs:
      - /tmp:size=64m,mode=1777
    cap_drop:
      - ALL
    security_opt:
      - no-new-privileges:true
    init: true
    stop_grace_period: 20s
    restart: unless-stopped

  worker:
    profiles: ["scale-out"]
    image: gaitsynth:latest
    command: ["worker", "--threads", "1"]
    environment:
      GAITSYNTH_STORE: postgresql://gaitsynth:${GAITSYNTH_DB_PASSWORD}@postgres:5432/gaitsynth
      GAITSYNTH_LEASE: ${GAITSYNTH_LEASE:-30}
    depends_on:
      postgres:
        condition: service_healthy
    read_only: true
    cap_drop:
      - ALL
    security_opt:
      - no-new-privileges:true
    init: true
    # SIGTERM: running jobs finish within --shutdown-grace (8 s), the rest go back to the queue
    stop_grace_period: 20s
    restart: unless-stopped

volumes:
  gaitsynth-data:
  gaitsynth-pg:
