#!/usr/bin/env bash
# The whole test suite twice: on SQLite, then on a throwaway PostgreSQL cluster on 127.0.0.1.
#
#   scripts/test.sh [PYTEST ARGS...]     (make test ARGS="-k foo" passes ARGS here)
#
#   SIDEWALK_TEST_POSTGRES=0             SQLite pass only
#   SIDEWALK_TEST_REQUIRE_POSTGRES=1     fail when PostgreSQL is not installed (.ci/run sets it)
#   SIDEWALK_TEST_PG_BINDIR=DIR          where initdb and pg_ctl are (default: pg_config --bindir,
#                                        else the newest /usr/lib/postgresql/*/bin)
#   SIDEWALK_TEST_DATABASE_URL=URL       use this server for the PostgreSQL pass instead of a
#                                        throwaway cluster; the role needs CREATEDB, as every
#                                        test creates (and drops) its own database there
#   PYTHON=.venv/bin/python              the interpreter that runs pytest
#
# Exits non-zero when either pass fails (pytest's 5, no tests collected, included).
set -uo pipefail
cd "$(dirname "$0")/.."

PYTHON="${PYTHON:-.venv/bin/python}"
own_url="${SIDEWALK_TEST_DATABASE_URL:-}"
unset SIDEWALK_TEST_DATABASE_URL
pgdir=""
pg_user=""
pg_bin=""
pg_url=""
summary=()
failed=0

log() { printf 'scripts/test.sh: %s\n' "$*" >&2; }

# As root, the cluster runs as the postgres user: initdb and postgres refuse to run as root.
# From /, as that user may not be allowed into the checkout (a clone under /root).
as_pg() {
  if [[ -n "$pg_user" ]]; then (cd / && runuser -u "$pg_user" -- "$@"); else "$@"; fi
}

cleanup() {
  if [[ -n "$pgdir" && -d "$pgdir" ]]; then
    if [[ -f "$pgdir/data/postmaster.pid" ]]; then
      as_pg "$pg_bin/pg_ctl" stop -D "$pgdir/data" -m immediate -s >/dev/null 2>&1 || true
    fi
    rm -rf "$pgdir"
  fi
}
trap cleanup EXIT
trap 'log "interrupted"; exit 130' INT TERM

# One pytest run; records its wall time and result for the summary at the end.
run_pass() {
  local name="$1" start rc secs
  shift
  log "$name pass: $PYTHON -m pytest $*"
  start=$(date +%s)
  "$PYTHON" -m pytest "$@"
  rc=$?
  secs=$(($(date +%s) - start))
  if [[ $rc -eq 0 ]]; then
    summary+=("$name: passed in ${secs}s")
  else
    [[ $rc -eq 5 ]] && log "$name pass collected no tests"
    summary+=("$name: FAILED (pytest exit $rc) in ${secs}s")
    failed=1
  fi
}

find_pg_bin() {
  local dir
  if [[ -n "${SIDEWALK_TEST_PG_BINDIR:-}" ]]; then
    [[ -x "$SIDEWALK_TEST_PG_BINDIR/initdb" && -x "$SIDEWALK_TEST_PG_BINDIR/pg_ctl" ]] || return 1
    echo "$SIDEWALK_TEST_PG_BINDIR"
    return 0
  fi
  if command -v pg_config >/dev/null 2>&1; then
    dir=$(pg_config --bindir 2>/dev/null) || dir=""
    if [[ -x "$dir/initdb" && -x "$dir/pg_ctl" ]]; then
      echo "$dir"
      return 0
    fi
  fi
  # Debian keeps the server binaries off PATH; the newest version wins.
  for dir in $(ls -d /usr/lib/postgresql/*/bin 2>/dev/null | sort -V -r); do
    if [[ -x "$dir/initdb" && -x "$dir/pg_ctl" ]]; then
      echo "$dir"
      return 0
    fi
  done
  if command -v initdb >/dev/null 2>&1 && command -v pg_ctl >/dev/null 2>&1; then
    dirname "$(command -v initdb)"
    return 0
  fi
  return 1
}

free_port() {
  "$PYTHON" -c 'import socket
s = socket.socket()
s.bind(("127.0.0.1", 0))
print(s.getsockname()[1])'
}

# Starts a throwaway cluster in a temporary folder and sets pg_url, the tests' admin URL.
# Not in a subshell: cleanup needs pgdir and pg_user.
start_cluster() {
  local password port attempt
  if [[ $(id -u) -eq 0 ]]; then
    pg_user=postgres
    if ! id -u "$pg_user" >/dev/null 2>&1; then
      log "running as root but there is no 'postgres' user to run the cluster as"
      return 1
    fi
  fi
  pgdir=$(mktemp -d "${TMPDIR:-/tmp}/sidewalk-pg.XXXXXX") || return 1
  chmod 700 "$pgdir"
  password=$("$PYTHON" -c 'import secrets; print(secrets.token_hex(16))')
  printf '%s\n' "$password" >"$pgdir/pw"
  [[ -n "$pg_user" ]] && chown -R "$pg_user" "$pgdir"
  # Password authentication on both the socket and TCP: other local users share 127.0.0.1.
  # No locale: text sorts by code point, as on SQLite.
  if ! as_pg "$pg_bin/initdb" -D "$pgdir/data" -U sidewalk_admin --pwfile="$pgdir/pw" \
    --auth-local=scram-sha-256 --auth-host=scram-sha-256 -E UTF8 --no-locale \
    >"$pgdir/initdb.log" 2>&1; then
    cat "$pgdir/initdb.log" >&2
    return 1
  fi
  # A free port can be taken between the probe and the bind: try a few.
  for attempt in 1 2 3; do
    port=$(free_port) || return 1
    # fsync off and friends: the cluster is thrown away, durability buys nothing here. The
    # zone is not UTC, so any dependence on the server's time zone shows up in the tests.
    if as_pg "$pg_bin/pg_ctl" start -D "$pgdir/data" -l "$pgdir/server.log" -w -t 60 -s -o \
      "-c listen_addresses=127.0.0.1 -c port=$port -c unix_socket_directories=$pgdir \
       -c fsync=off -c synchronous_commit=off -c full_page_writes=off \
       -c timezone=America/Chicago -c max_connections=200" >/dev/null; then
      break
    fi
    port=""
  done
  if [[ -z "$port" ]]; then
    cat "$pgdir/server.log" >&2
    return 1
  fi
  # The tests run as a plain role with CREATEDB, as a lab's application role would.
  if ! PGPASSWORD="$password" "$pg_bin/psql" -q -X -v ON_ERROR_STOP=1 -h 127.0.0.1 -p "$port" \
    -U sidewalk_admin -d postgres \
    -c "CREATE ROLE sidewalk LOGIN CREATEDB PASSWORD '$password'" \
    -c "CREATE DATABASE sidewalk OWNER sidewalk" >&2; then
    return 1
  fi
  pg_url="postgresql+psycopg://sidewalk:$password@127.0.0.1:$port/sidewalk"
}

run_pass SQLite "$@"

if [[ "${SIDEWALK_TEST_POSTGRES:-1}" == "0" ]]; then
  if [[ "${SIDEWALK_TEST_REQUIRE_POSTGRES:-0}" == "1" ]]; then
    summary+=("PostgreSQL: FAILED (SIDEWALK_TEST_POSTGRES=0 with SIDEWALK_TEST_REQUIRE_POSTGRES=1)")
    failed=1
  else
    summary+=("PostgreSQL: skipped (SIDEWALK_TEST_POSTGRES=0)")
  fi
elif [[ -n "$own_url" ]]; then
  SIDEWALK_TEST_DATABASE_URL="$own_url" run_pass PostgreSQL "$@"
elif pg_bin=$(find_pg_bin); then
  log "starting a throwaway PostgreSQL cluster ($pg_bin)"
  if start_cluster; then
    SIDEWALK_TEST_DATABASE_URL="$pg_url" run_pass PostgreSQL "$@"
  else
    summary+=("PostgreSQL: FAILED (the throwaway cluster did not start)")
    failed=1
  fi
else
  msg="no PostgreSQL server binaries (initdb, pg_ctl) found; install them with:"
  msg+=" apt-get install postgresql"
  if [[ "${SIDEWALK_TEST_REQUIRE_POSTGRES:-0}" == "1" ]]; then
    summary+=("PostgreSQL: FAILED (required by SIDEWALK_TEST_REQUIRE_POSTGRES=1): $msg")
    failed=1
  else
    summary+=("PostgreSQL: pass skipped: $msg")
  fi
fi

for line in "${summary[@]}"; do log "$line"; done
exit "$failed"
