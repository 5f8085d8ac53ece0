# syntax=docker/dockerfile:1
# PostgreSQL 15 from Debian bookworm's own `postgresql` package (the version the tests run), for
# the local farm of docker/compose.yml. Production uses a managed PostgreSQL (docs/DEPLOY.md).
# Build context: docker/postgres.
FROM debian:bookworm-slim
RUN apt-get update \
 && apt-get install -y --no-install-recommends postgresql-15 \
 && rm -rf /var/lib/apt/lists/* \
 && mkdir -p /var/lib/postgresql/data /run/postgresql \
 && chown -R postgres:postgres /var/lib/postgresql /run/postgresql
COPY entrypoint.sh /usr/local/bin/sigparam-postgres
USER postgres
VOLUME ["/var/lib/postgresql/data"]
EXPOSE 5432
STOPSIGNAL SIGINT
ENTRYPOINT ["/usr/local/bin/sigparam-postgres"]
