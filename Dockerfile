# syntax=docker/dockerfile:1
# shaftslam HTTP service. Untested here (no Docker engine on the development machines).
#   docker build -t shaftslam .
#   docker run -p 8080:8080 shaftslam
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
    && useradd --system --uid 10001 --no-create-home --shell /usr/sbin/nologin shaftslam
COPY --from=build /usr/local/bin/shaftslam /usr/local/bin/shaftslam
COPY config/default.toml /etc/shaftslam/default.toml
USER 10001:10001
ENV SHAFTSLAM__SERVER__BIND=0.0.0.0:8080
EXPOSE 8080
HEALTHCHECK --interval=10s --timeout=3s --start-period=5s --retries=3 \
    CMD curl -fsS http://127.0.0.1:8080/healthz || exit 1
STOPSIGNAL SIGTERM
ENTRYPOINT ["/usr/local/bin/shaftslam", "serve"]
