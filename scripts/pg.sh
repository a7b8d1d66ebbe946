#!/usr/bin/env bash
# A throw-away PostgreSQL cluster on a loopback port, for the tests (issue 23). Sourced:
#   source scripts/pg.sh && pg_start    # initdb into a temp folder, pg_ctl start, exports
#                                       # DEXFLY_TEST_POSTGRES=postgres://dexfly@127.0.0.1:PORT/postgres
#   pg_stop                             # stops it and removes the folder
# Run as a script: `bash scripts/pg.sh start|stop DIR`. Debian's PostgreSQL 15 (scripts/setup.sh
# installs it when missing). As root, the server runs as the `postgres` user (initdb refuses root).

pg_bin() {
  local d
  d="$(ls -d /usr/lib/postgresql/*/bin 2>/dev/null | sort -V | tail -1)"
  if [ -z "$d" ] || [ ! -x "$d/initdb" ]; then
    echo "pg.sh: PostgreSQL is not installed (apt-get install -y postgresql-15)" >&2
    return 1
  fi
  echo "$d"
}

# Runs a PostgreSQL binary as the cluster's owner.
pg_as_owner() {
  if [ "$(id -u)" = 0 ]; then runuser -u postgres -- "$@"; else "$@"; fi
}

pg_start() {
  local bin port
  bin="$(pg_bin)" || return 1
  DEXFLY_PG_DIR="$(mktemp -d /tmp/dexfly-pg.XXXXXX)"
  [ "$(id -u)" = 0 ] && chown postgres: "$DEXFLY_PG_DIR"
  pg_as_owner "$bin/initdb" -D "$DEXFLY_PG_DIR/data" -U dexfly --auth=trust -E UTF8 \
    --locale=C --no-instructions >"$DEXFLY_PG_DIR/initdb.log" 2>&1 \
    || { cat "$DEXFLY_PG_DIR/initdb.log" >&2; return 1; }
  # A free loopback port: the kernel picks one, PostgreSQL takes it a moment later.
  port="$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')"
  # Throw-away data: no fsync, unless DEXFLY_PG_DURABLE=1 (benchmarks: commits as production
  # makes them). Enough connections for the suites' parallel pools.
  local durability="-c fsync=off -c synchronous_commit=off -c full_page_writes=off"
  [ "${DEXFLY_PG_DURABLE:-0}" = 1 ] && durability=""
  pg_as_owner "$bin/pg_ctl" -D "$DEXFLY_PG_DIR/data" -l "$DEXFLY_PG_DIR/server.log" -w -t 60 \
    -o "-p $port -k $DEXFLY_PG_DIR -c listen_addresses=127.0.0.1 $durability \
        -c max_connections=400" start >/dev/null \
    || { cat "$DEXFLY_PG_DIR/server.log" >&2; return 1; }
  export DEXFLY_PG_DIR
  export DEXFLY_TEST_POSTGRES="postgres://dexfly@127.0.0.1:$port/postgres"
  echo "pg.sh: PostgreSQL $("$bin/postgres" --version | awk '{print $3}') at $DEXFLY_TEST_POSTGRES ($DEXFLY_PG_DIR)" >&2
}

pg_stop() {
  local dir="${1:-${DEXFLY_PG_DIR:-}}" bin
  [ -n "$dir" ] && [ -d "$dir" ] || return 0
  bin="$(pg_bin)" || return 0
  pg_as_owner "$bin/pg_ctl" -D "$dir/data" -m fast -w stop >/dev/null 2>&1 || true
  rm -rf "$dir"
}

if [ "${BASH_SOURCE[0]}" = "$0" ]; then
  set -euo pipefail
  case "${1:-}" in
    start) pg_start; echo "export DEXFLY_TEST_POSTGRES=$DEXFLY_TEST_POSTGRES DEXFLY_PG_DIR=$DEXFLY_PG_DIR" ;;
    stop) pg_stop "${2:-}" ;;
    *) echo "usage: bash scripts/pg.sh start | stop DIR (or source it: pg_start / pg_stop)" >&2; exit 2 ;;
  esac
fi
