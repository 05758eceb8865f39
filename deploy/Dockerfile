# The image the cluster examples run (`deploy/k8s-indexed-job.yaml`): the `flightbench` binary
# on PATH in a slim Debian. Build from the repository root, naming the revision so that every
# campaign's manifest records it (the build context holds no `.git`):
#
#   docker build -f deploy/Dockerfile --build-arg REVISION="$(git rev-parse HEAD)" \
#       -t registry.example.org/flightbench:latest .
FROM rust:1-bookworm AS build
ARG REVISION=unknown
WORKDIR /src
# Only what the release binary is built from: the workspace (Cargo.toml declares the benches,
# so they come too).
COPY Cargo.toml Cargo.lock ./
COPY crates crates
COPY src src
COPY schemas schemas
COPY benches benches
RUN FLIGHTBENCH_GIT_REVISION="$REVISION" cargo build --release --locked --bin flightbench

FROM debian:bookworm-slim
COPY --from=build /src/target/release/flightbench /usr/local/bin/flightbench
CMD ["flightbench", "campaign", "run"]
