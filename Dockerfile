# syntax=docker/dockerfile:1
# shaftslam HTTP service. This image cannot be built here (no container engine runs on the
# development machines or in CI); what can be checked without one is: tests/deploy_container.rs
# reads this file's final stage (USER, WORKDIR, ENV, VOLUME, ENTRYPOINT) and starts the release
# binary exactly as that stage would, as uid 10001 in a working directory it cannot write.
#   docker build -t shaftslam .
#   docker run -p 8080:8080 -v shaftslam-data:/var/lib/shaftslam/data shaftslam
# Several replicas sharing a Redis behind nginx: deploy/compose.yaml (deploy/README.md).
# Settings: config/default.toml is built in; override with SHAFTSLAM__SECTION__KEY variables
# (e.g. -e SHAFTSLAM__LOG__FORMAT=json) or mount a file and pass --config FILE.

FROM rust:1-slim-bookworm AS build
WORKDIR /src
COPY . .
# The cache mounts (BuildKit) keep the registry and build artefacts between builds.
RUN --mount=type=cache,target=/usr/local/cargo/registry \
    --mount=type=cache,target=/src/target \
    cargo build --release --locked --bin shaftslam \
    && cp target/release/shaftslam /usr/local/bin/shaftslam \
    && strip /usr/local/bin/shaftslam

FROM debian:bookworm-slim
RUN apt-get update \
    && apt-get install -y --no-install-recommends curl ca-certificates \
    && rm -rf /var/lib/apt/lists/* \
    && useradd --system --uid 10001 --no-create-home --shell /usr/sbin/nologin shaftslam \
    && install -d -o root -g root -m 0755 /var/lib/shaftslam \
    && install -d -o 10001 -g 10001 -m 0755 /var/lib/shaftslam/data
COPY --from=build /usr/local/bin/shaftslam /usr/local/bin/shaftslam
COPY config/default.toml /etc/shaftslam/default.toml
# The job store lives in jobs.data_dir, "data" by default, relative to the working directory.
# The working directory itself belongs to root and is not writable by the service's user: only
# its data directory is. (With WORKDIR / the server could not create "data" and stopped with
# "opening the job store: ... creating data: Permission denied".)
WORKDIR /var/lib/shaftslam
# The data directory is a volume. Docker (and Podman) fill a new, empty named volume from the
# image's directory at its mount point, ownership and mode included, so a named volume mounted
# here is writable by uid 10001 without any chown at start. A bind mount (-v /host/dir:...) is
# taken as it is: the host directory must then be writable by uid 10001 itself. Kubernetes does
# not copy image content into volumes: there an emptyDir (writable by any uid) or a persistent
# volume with fsGroup 10001 is mounted at this path (deploy/kubernetes.yaml).
VOLUME /var/lib/shaftslam/data
USER 10001:10001
ENV SHAFTSLAM__SERVER__BIND=0.0.0.0:8080
EXPOSE 8080
HEALTHCHECK --interval=10s --timeout=3s --start-period=5s --retries=3 \
    CMD curl -fsS http://127.0.0.1:8080/healthz || exit 1
STOPSIGNAL SIGTERM
ENTRYPOINT ["/usr/local/bin/shaftslam", "serve"]
