# gaitsynth container image: built on Debian 12 by the README's own scripts, run from a slim
# Debian 12 image as a non-root user. From the repository root:
#
#   docker build -f docker/Dockerfile -t gaitsynth .
#   docker run -d -p 127.0.0.1:8080:8080 -e GAITSYNTH_TOKEN=... -v gaitsynth-data:/data gaitsynth
#
# See docker/README.md. The packages come only from scripts/install-deps.sh (scripts/packages.txt,
# the build list, here; scripts/packages-runtime.txt in the runtime stage; the test tools of
# scripts/packages-test.txt are never installed); tests/scripts/deploy.sh checks this file against
# those lists and the runtime list against `ldd` of the built binary.

# ---- build: the -dev packages, then scripts/build.sh as a checkout does, without the tests -----
FROM debian:bookworm-slim AS build
SHELL ["/bin/bash", "-o", "pipefail", "-c"]
WORKDIR /src
# The package lists first: this layer is rebuilt only when they change.
COPY scripts/install-deps.sh scripts/packages.txt scripts/
RUN bash scripts/install-deps.sh --build \
 && rm -rf /var/lib/apt/lists/*
COPY . .
# `rm -rf build`: a build tree copied from a checkout (legacy builder, no .dockerignore) would
# point CMake at the wrong source directory.
RUN rm -rf build \
 && GAITSYNTH_TESTS=OFF bash scripts/build.sh --target gaitsynth --target gaitsynth-service \
 && ./build/gaitsynth robot > /dev/null \
 && ./build/gaitsynth serve --help > /dev/null

# ---- runtime: only the libraries the binary links and loads ----------------------------------
FROM debian:bookworm-slim AS runtime
SHELL ["/bin/bash", "-o", "pipefail", "-c"]
COPY scripts/install-deps.sh scripts/packages-runtime.txt /tmp/gaitsynth-deps/
RUN bash /tmp/gaitsynth-deps/install-deps.sh --runtime \
 && rm -rf /var/lib/apt/lists/* /tmp/gaitsynth-deps
# A fixed uid/gid so that volumes and bind mounts can be prepared for it (chown 10001:10001).
RUN groupadd --system --gid 10001 gaitsynth \
 && useradd --system --uid 10001 --gid 10001 --home-dir /nonexistent --no-create-home \
      --shell /usr/sbin/nologin gaitsynth \
 && install -d -o 10001 -g 10001 -m 0750 /data
COPY --from=build /src/build/gaitsynth /usr/local/bin/gaitsynth
COPY --from=build /src/build/gaitsynth-service /usr/local/bin/gaitsynth-service
COPY --from=build /src/web/ /usr/local/share/gaitsynth/web/
COPY docker/entrypoint.sh /usr/local/bin/gaitsynth-entrypoint
COPY docker/healthcheck.sh /usr/local/bin/gaitsynth-healthcheck

# Every setting of `gaitsynth serve` also reads its GAITSYNTH_* variable (docker/README.md).
# MESA_SHADER_CACHE_DISABLE: the image renders with llvmpipe and has no writable home for a cache.
ENV GAITSYNTH_HOST=0.0.0.0 \
    GAITSYNTH_PORT=8080 \
    GAITSYNTH_DATA=/data \
    GAITSYNTH_WEB=/usr/local/share/gaitsynth/web \
    GAITSYNTH_LOG_LEVEL=info \
    MESA_SHADER_CACHE_DISABLE=true

USER 10001:10001
WORKDIR /data
VOLUME ["/data"]
EXPOSE 8080
# SIGTERM (docker stop) lets running jobs finish for --shutdown-grace (8 s), then re-queues them:
# give `docker stop` more than that (compose.yaml: stop_grace_period).
STOPSIGNAL SIGTERM
HEALTHCHECK --interval=30s --timeout=5s --start-period=15s --retries=3 \
  CMD ["/bin/bash", "/usr/local/bin/gaitsynth-healthcheck"]
ENTRYPOINT ["/bin/bash", "/usr/local/bin/gaitsynth-entrypoint"]
CMD ["serve"]

LABEL org.opencontainers.image.title="gaitsynth" \
      org.opencontainers.image.description="Optimal walking gaits for a planar five-link biped, over HTTP" \
      org.opencontainers.image.base.name="docker.io/library/debian:bookworm-slim"
