# rotoropt service image: builds the release binary, runs `rotoropt serve` on an embedded SQLite
# database in /data (set ROTOROPT_DATABASE_URL=postgres://… to use PostgreSQL instead).
FROM rust:1.95-bookworm AS build
WORKDIR /src
# The whole tree: Cargo.toml declares bench/test targets whose files must exist.
COPY . .
RUN cargo build --release --locked --bin rotoropt

FROM debian:bookworm-slim
RUN apt-get update \
 && apt-get install -y --no-install-recommends ca-certificates \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --system --home /data --create-home rotoropt
COPY --from=build /src/target/release/rotoropt /usr/local/bin/rotoropt
USER rotoropt
WORKDIR /data
# Reachable from the network: keys are required (create one first, see README.md).
ENV ROTOROPT_BIND=0.0.0.0:8080 \
    ROTOROPT_DATABASE_URL=sqlite:///data/rotoropt.db \
    ROTOROPT_AUTH=required \
    ROTOROPT_LOG=info
EXPOSE 8080
ENTRYPOINT ["rotoropt"]
CMD ["serve"]
