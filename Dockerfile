# The image the Kubernetes example of docs/batches.md runs (`registry.example.com/taskframe:latest`):
#   docker build -t registry.example.com/taskframe:latest .
#   docker push registry.example.com/taskframe:latest
# The task files and manifests are copied to /work, the Job's workingDir, so
# `taskframe batch tasks/peg_sweep.yaml` resolves as it does in a checkout.
FROM rust:1.89-bookworm AS build
WORKDIR /src
COPY . .
RUN cargo build --release --locked --bin taskframe

FROM debian:bookworm-slim
COPY --from=build /src/target/release/taskframe /usr/local/bin/taskframe
COPY tasks /work/tasks
COPY robots /work/robots
COPY tests/negative /work/tests/negative
WORKDIR /work
ENTRYPOINT []
CMD ["taskframe", "--help"]
