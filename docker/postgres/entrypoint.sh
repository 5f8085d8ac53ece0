#!/bin/sh
# First start (in PGDATA, default /var/lib/postgresql/data): a cluster with the superuser
# POSTGRES_USER (password POSTGRES_PASSWORD, scram-sha-256 over TCP) and the database POSTGRES_DB.
# Then PostgreSQL in the foreground (port PGPORT, default 5432), with the arguments given.
set -eu
bin=/usr/lib/postgresql/15/bin
data=${PGDATA:-/var/lib/postgresql/data}
if [ ! -s "$data/PG_VERSION" ]; then
  pw=$(mktemp)
  printf '%s' "$POSTGRES_PASSWORD" > "$pw"
  "$bin/initdb" -D "$data" -U "$POSTGRES_USER" --pwfile="$pw" --auth-host=scram-sha-256 --auth-local=peer \
    -E UTF8 --locale=C.UTF-8
  rm -f "$pw"
  echo "listen_addresses = '*'" >> "$data/postgresql.conf"
  echo "host all all 0.0.0.0/0 scram-sha-256" >> "$data/pg_hba.conf"
  echo "CREATE DATABASE \"$POSTGRES_DB\" OWNER \"$POSTGRES_USER\"" | "$bin/postgres" --single -D "$data" postgres
fi
exec "$bin/postgres" -D "$data" "$@"
