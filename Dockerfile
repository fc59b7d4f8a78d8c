# gaitkeeper service image: build with the Rust toolchain, run on a slim Debian as a non-root user.
#   docker build -t gaitkeeper .
#   docker run -p 8080:8080 -v gaitkeeper-data:/data -e GAITKEEPER_ADMIN_KEY=gk_admin_<64 hex> gaitkeeper
# The data folder is made private to the service's user (0700, files 0600).
FROM rust:1.95-slim-bookworm AS build
WORKDIR /src
# Exactly what the build reads: the manifest and lock, the sources, the migrations and the web
# console, the impostor cohort and the background walks (all embedded in the binary),
# and the benches the manifest names. `.ci/docker-context`
# checks in CI that these files suffice.
COPY Cargo.toml Cargo.lock ./
COPY src ./src
COPY migrations ./migrations
COPY web ./web
# The impostor cohort, background model and background walks are compiled into the binary.
COPY data/cohort ./data/cohort
COPY data/cmu/subjects/02 ./data/cmu/subjects/02
COPY data/cmu/subjects/05 ./data/cmu/subjects/05
COPY data/cmu/subjects/06 ./data/cmu/subjects/06
COPY data/cmu/subjects/10 ./data/cmu/subjects/10
COPY benches ./benches
RUN cargo build --release --locked --bin gaitkeeper

FROM debian:bookworm-slim
RUN apt-get update \
 && apt-get install -y --no-install-recommends ca-certificates curl \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --system --uid 10001 --home-dir /data --shell /usr/sbin/nologin gaitkeeper \
 && mkdir -p /data && chown gaitkeeper:gaitkeeper /data && chmod 0700 /data
COPY --from=build /src/target/release/gaitkeeper /usr/local/bin/gaitkeeper
USER gaitkeeper
ENV GAITKEEPER_BIND=0.0.0.0:8080 \
    GAITKEEPER_DATA=/data \
    GAITKEEPER_LOG_FORMAT=json
VOLUME ["/data"]
EXPOSE 8080
HEALTHCHECK --interval=15s --timeout=3s --start-period=20s --retries=3 \
  CMD curl -fsS http://127.0.0.1:8080/health/ready || exit 1
ENTRYPOINT ["gaitkeeper"]
CMD ["serve"]
