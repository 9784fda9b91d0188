#!/usr/bin/env bash
# The "beyond one machine" benchmarks of BENCHMARKS.md (issue 14), on a release build, loopback,
# SQLite and PostgreSQL side by side:
#
#   fleet     GET /api/fleet as the dashboard's fleet page asks for it (no query: every pump) at
#             fixed rates (oha), 10 000 pumps × 20 tests, one `pumpwatch serve --workers 0` per
#             store: p50 / p99 / max, answers and errors;
#   reassess  re-assessing 10 000 tests (500 pumps × 20) with one and with two `pumpwatch worker`
#             processes next to a `pumpwatch serve --workers 0`: wall time from the POST that
#             queues it to the job's success, tests per second, and the ratio;
#   pages     issue 33: the fleet's filtered, sorted pages (with `q=` serial search and `site=`)
#             and `GET /api/fleet/summary`, each at PAGE_RATE for DURATION (oha), 10 000 pumps ×
#             20 tests, one `pumpwatch serve --workers 0` per store: p50 / p99 / max, answers.
#
# Usage, from the workspace root:
#
#   cargo build --release -p pumpwatch-server --bin pumpwatch --example seed_fleet
#   tests/bench/scale.sh seed       # a PostgreSQL of its own (PGDIR), the four seeded stores
#   tests/bench/scale.sh fleet      # the fleet summary on both stores
#   tests/bench/scale.sh reassess   # the re-assessments on both stores
#   tests/bench/scale.sh pages      # the filtered pages and the summaries on both stores
#   tests/bench/scale.sh pg-stop    # stop that PostgreSQL (its folder stays; `pg-start` again)
#
# PostgreSQL: Debian's server binaries (/usr/lib/postgresql/*/bin, as `cargo xtask test-postgres`
# uses them), a cluster in PGDIR on PGPORT, run as the `postgres` user when we are root; unlike the
# tests' throwaway server it keeps PostgreSQL's durable defaults (fsync, synchronous_commit on),
# as SQLite here commits with synchronous = FULL. The seeded stores are never changed: the fleet
# runs serve them read-only in effect (no job runs), and each re-assessment runs on a fresh copy
# (`sqlite3 .backup`; `CREATE DATABASE … TEMPLATE`).
#
# Needs: oha, curl, jq, sqlite3, psql. Settings from the environment:
set -euo pipefail

BIN=${BIN:-${CARGO_TARGET_DIR:-target}/release/pumpwatch}
SEED=${SEED:-${CARGO_TARGET_DIR:-target}/release/examples/seed_fleet}
OHA=${OHA:-oha}
WORK=${WORK:-/tmp/bench/scale}
PGDIR=${PGDIR:-/tmp/bench/scale-pg}
PGPORT=${PGPORT:-55432}
PORT=${PORT:-18090}
ADMIN_PASSWORD=${ADMIN_PASSWORD:-bench-password}
BACKENDS=${BACKENDS:-"sqlite postgres"}
FLEET_PUMPS=${FLEET_PUMPS:-10000}
REASSESS_PUMPS=${REASSESS_PUMPS:-500}
TESTS=${TESTS:-20}
RATES=${RATES:-"200 1000"}
DURATION=${DURATION:-30s}
FLEET_QUERY=${FLEET_QUERY:-}          # e.g. "?page=1&per_page=50"; the dashboard sends none
ACCEPT_ENCODING=${ACCEPT_ENCODING-gzip} # what a browser sends; empty: no Accept-Encoding header
PROCESSES=${PROCESSES:-"1 2"}         # worker processes per re-assessment run
WORKER_SLOTS=${WORKER_SLOTS:-"1 2"}   # `pumpwatch worker --workers K`
RUNS=${RUNS:-1}                       # re-assessment runs per setting
PAGE_RATE=${PAGE_RATE:-200}           # `pages`: requests per second
# `pages`: the requests, one per line (paths under /api); the issue's filtered page, the same with
# a serial search and with a site, and the summaries.
PAGE_PATHS=${PAGE_PATHS:-"/fleet?status=warning&sort=leakage&order=desc&per_page=50
/fleet?q=B012&sort=leakage&order=desc&per_page=50
/fleet?site=Hamburg%20mill&status=warning&sort=leakage&order=desc&per_page=50
/fleet/summary"}

PG_URL_BASE="postgres://postgres@127.0.0.1:$PGPORT"
mkdir -p "$WORK"

as_pg() { if [[ $(id -u) == 0 ]]; then runuser -u postgres -- "$@"; else "$@"; fi; }
pg_bin() { find /usr/lib/postgresql -maxdepth 2 -name bin -type d | sort -V | tail -1; }
pg_start() {
    local bin; bin=$(pg_bin)
    [[ -n $bin ]] || { echo "scale.sh: no /usr/lib/postgresql/*/bin (apt-get install postgresql)" >&2; exit 2; }
    if [[ ! -d $PGDIR/data ]]; then
        mkdir -p "$PGDIR"
        [[ $(id -u) == 0 ]] && chown postgres "$PGDIR"
        as_pg "$bin/initdb" -D "$PGDIR/data" -A trust -U postgres --no-locale -E UTF8 >/dev/null
    fi
    if ! as_pg "$bin/pg_ctl" -D "$PGDIR/data" status >/dev/null 2>&1; then
        as_pg "$bin/pg_ctl" -D "$PGDIR/data" -l "$PGDIR/log" -w start \
            -o "-p $PGPORT -k $PGDIR -c listen_addresses=127.0.0.1 -c max_connections=200" >/dev/null
    fi
    echo "== PostgreSQL $("$bin/postgres" --version | awk '{print $3}') on 127.0.0.1:$PGPORT (data in $PGDIR/data)"
}
pg_stop() { as_pg "$(pg_bin)/pg_ctl" -D "$PGDIR/data" -m fast -w stop; }
psql_do() { psql -q -v ON_ERROR_STOP=1 -d "$PG_URL_BASE/postgres" -c "$1"; }
pg_has_db() { [[ $(psql -tA -d "$PG_URL_BASE/postgres" -c "SELECT count(*) FROM pg_database WHERE datname = '$1'") == 1 ]]; }

store_url() { # store_url BACKEND NAME
    case $1 in
        sqlite) echo "sqlite:$WORK/$2.db" ;;
        postgres) echo "$PG_URL_BASE/$2" ;;
    esac
}
store_size() { # store_size BACKEND NAME
    case $1 in
        sqlite) du -h "$WORK/$2.db" | cut -f1 ;;
        postgres) psql -tA -d "$PG_URL_BASE/postgres" -c "SELECT pg_size_pretty(pg_database_size('$2'))" ;;
    esac
}
sql() { # sql BACKEND NAME QUERY: one value
    case $1 in
        sqlite) sqlite3 "$WORK/$2.db" "$3" ;;
        postgres) psql -tA -d "$PG_URL_BASE/$2" -c "$3" ;;
    esac
}
copy_store() { # copy_store BACKEND FROM TO: a fresh copy of a seeded store
    case $1 in
        sqlite) rm -f "$WORK/$3.db" "$WORK/$3.db-wal" "$WORK/$3.db-shm"
                sqlite3 "$WORK/$2.db" ".backup '$WORK/$3.db'" ;;
        postgres) psql_do "DROP DATABASE IF EXISTS $3"; psql_do "CREATE DATABASE $3 TEMPLATE $2" ;;
    esac
}

seed_one() { # seed_one BACKEND NAME PUMPS
    local backend=$1 name=$2 pumps=$3
    if [[ $backend == sqlite && -f $WORK/$name.db ]] || { [[ $backend == postgres ]] && pg_has_db "$name"; }; then
        echo "== $backend $name: seeded already ($(store_size "$backend" "$name"))"
        return
    fi
    [[ $backend == postgres ]] && psql_do "CREATE DATABASE $name"
    echo "== seeding $backend $name: $pumps pumps × $TESTS tests"
    local t0; t0=$(date +%s.%N)
    "$SEED" --database "$(store_url "$backend" "$name")" --pumps "$pumps" --tests "$TESTS" \
        --shared-files --admin-password "$ADMIN_PASSWORD" 2>&1 | sed 's/^/   /'
    echo "   $(awk -v a="$t0" -v b="$(date +%s.%N)" 'BEGIN {printf "%.0f", b - a}') s; $(store_size "$backend" "$name")"
}

SERVER_PID=
WORKER_PIDS=()
stop_all() {
    local pid
    for pid in "${WORKER_PIDS[@]}" $SERVER_PID; do
        if kill -0 "$pid" 2>/dev/null; then kill -TERM "$pid"; wait "$pid" 2>/dev/null || true; fi
    done
    WORKER_PIDS=()
    SERVER_PID=
}
trap stop_all EXIT

start_server() { # start_server URL LOG
    RUST_LOG="info,sqlx=warn,diffsol=warn" "$BIN" serve --addr "127.0.0.1:$PORT" --database "$1" \
        --static-dir static --workers 0 2>"$2" &
    SERVER_PID=$!
    for _ in $(seq 300); do
        curl -fsS "http://127.0.0.1:$PORT/healthz" >/dev/null 2>&1 && return
        kill -0 "$SERVER_PID" 2>/dev/null || { echo "the server ended:" >&2; cat "$2" >&2; exit 1; }
        sleep 0.1
    done
    echo "the server did not answer in 30 s" >&2; exit 1
}
sign_in() { # → TOKEN
    local csrf
    csrf=$(curl -fsS -c "$WORK/cookies" -H 'Content-Type: application/json' \
        -d "{\"username\":\"admin\",\"password\":\"$ADMIN_PASSWORD\"}" \
        "http://127.0.0.1:$PORT/api/auth/login" | jq -r .csrf_token)
    curl -fsS -b "$WORK/cookies" -H "X-CSRF-Token: $csrf" -H 'Content-Type: application/json' \
        -d '{"name":"scale.sh"}' "http://127.0.0.1:$PORT/api/tokens" | jq -r .token
}
rss() { awk '/^VmRSS|^VmHWM/ {printf "%s %.1f MB  ", $1, $2 / 1024}' "/proc/$1/status"; }

machine() {
    echo "== machine: $(nproc) cores, $(uname -m), $(date -u +%Y-%m-%dT%H:%M:%SZ), load $(cut -d' ' -f1-3 /proc/loadavg)," \
        "$(awk '/MemAvailable/ {printf "%.1f GB", $2 / 1048576}' /proc/meminfo) available; $("$BIN" --version 2>/dev/null || echo pumpwatch)"
}

fleet() {
    machine
    local backend rate
    for backend in $BACKENDS; do
        local name=fleet${FLEET_PUMPS}
        echo "== $backend: $(store_url "$backend" "$name") ($(store_size "$backend" "$name")):" \
            "$(sql "$backend" "$name" "SELECT (SELECT count(*) FROM pumps) || ' pumps, ' || (SELECT count(*) FROM step_tests) || ' tests, ' || (SELECT count(*) FROM blobs) || ' files'")"
        start_server "$(store_url "$backend" "$name")" "$WORK/fleet-$backend.log"
        local token; token=$(sign_in)
        local url="http://127.0.0.1:$PORT/api/fleet$FLEET_QUERY"
        curl -fsS -H "Authorization: Bearer $token" "$url" -o "$WORK/fleet.json"
        echo "   GET /api/fleet$FLEET_QUERY: $(jq '.pumps | length' "$WORK/fleet.json") pumps, $(stat -c %s "$WORK/fleet.json") bytes;" \
            "one request $(curl -fsS -o /dev/null -w '%{time_total}' -H "Authorization: Bearer $token" "$url") s; server $(rss "$SERVER_PID")"
        for _ in $(seq 20); do curl -fsS -o /dev/null -H "Authorization: Bearer $token" "$url"; done
        local encoding=()
        [ -n "$ACCEPT_ENCODING" ] && encoding=(-H "Accept-Encoding: $ACCEPT_ENCODING")
        echo "   Accept-Encoding: ${ACCEPT_ENCODING:-(none)}; the answer is" \
            "$(curl -fsS -o /dev/null -w '%{size_download}' "${encoding[@]}" -H "Authorization: Bearer $token" "$url") bytes on the wire"
        for rate in $RATES; do
            "$OHA" -z "$DURATION" -q "$rate" --latency-correction -w --no-tui --output-format json \
                "${encoding[@]}" -H "Authorization: Bearer $token" "$url" >"$WORK/oha-$backend-$rate.json"
            jq -r --arg rate "$rate" --arg d "$DURATION" '
                def ms: . * 1000 | . * 100 | round / 100;
                "   \($rate)/s for \($d): \(.summary.requestsPerSec | round) req/s answered;" +
                " p50 \(.latencyPercentiles.p50 | ms) ms, p90 \(.latencyPercentiles.p90 | ms) ms," +
                " p99 \(.latencyPercentiles.p99 | ms) ms, p99.9 \(.latencyPercentiles["p99.9"] | ms) ms," +
                " max \(.summary.slowest | ms) ms; success rate \(.summary.successRate);" +
                " status codes \(.statusCodeDistribution | tostring); errors \(.errorDistribution | tostring)"' \
                "$WORK/oha-$backend-$rate.json"
            echo "   server after: $(rss "$SERVER_PID")"
        done
        stop_all
    done
}

oha_report() { # oha_report JSON RATE: one line of the run's figures
    jq -r --arg rate "$2" --arg d "$DURATION" '
        def ms: . * 1000 | . * 100 | round / 100;
        "   \($rate)/s for \($d): \(.summary.requestsPerSec | round) req/s answered;" +
        " p50 \(.latencyPercentiles.p50 | ms) ms, p90 \(.latencyPercentiles.p90 | ms) ms," +
        " p99 \(.latencyPercentiles.p99 | ms) ms, p99.9 \(.latencyPercentiles["p99.9"] | ms) ms," +
        " max \(.summary.slowest | ms) ms; success rate \(.summary.successRate);" +
        " status codes \(.statusCodeDistribution | tostring); errors \(.errorDistribution | tostring)"' "$1"
}

pages() {
    machine
    local backend path n
    for backend in $BACKENDS; do
        local name=fleet${FLEET_PUMPS}
        echo "== $backend: $(store_url "$backend" "$name") ($(store_size "$backend" "$name")):" \
            "$(sql "$backend" "$name" "SELECT (SELECT count(*) FROM pumps) || ' pumps, ' || (SELECT count(*) FROM step_tests) || ' tests'")"
        start_server "$(store_url "$backend" "$name")" "$WORK/pages-$backend.log"
        local token; token=$(sign_in)
        n=0
        while IFS= read -r path; do
            [[ -n $path ]] || continue
            n=$((n + 1))
            local url="http://127.0.0.1:$PORT/api$path"
            curl -fsS -H "Authorization: Bearer $token" "$url" -o "$WORK/page.json"
            echo "   GET /api$path: $(jq -c 'if .pumps then "\(.pumps | length) of \(.total) pumps" else "\(.by_site | length) sites, \(.next_to_limit_total) due within \(.horizon_s / 86400) days" end' "$WORK/page.json"), $(stat -c %s "$WORK/page.json") bytes;" \
                "one request $(curl -fsS -o /dev/null -w '%{time_total}' -H "Authorization: Bearer $token" "$url") s"
            for _ in $(seq 20); do curl -fsS -o /dev/null -H "Authorization: Bearer $token" "$url"; done
            "$OHA" -z "$DURATION" -q "$PAGE_RATE" --latency-correction -w --no-tui --output-format json \
                -H "Authorization: Bearer $token" "$url" >"$WORK/oha-pages-$backend-$n.json"
            oha_report "$WORK/oha-pages-$backend-$n.json" "$PAGE_RATE"
        done <<<"$PAGE_PATHS"
        echo "   server after: $(rss "$SERVER_PID")"
        stop_all
    done
}

reassess_once() { # reassess_once BACKEND PROCESSES SLOTS RUN
    local backend=$1 procs=$2 slots=$3 run=$4
    local seed=reassess${REASSESS_PUMPS} name=reassessrun
    copy_store "$backend" "$seed" "$name"
    local url; url=$(store_url "$backend" "$name")
    start_server "$url" "$WORK/reassess-server.log"
    local i
    for i in $(seq "$procs"); do
        RUST_LOG="info,sqlx=warn,diffsol=warn" "$BIN" worker --database "$url" --workers "$slots" \
            2>"$WORK/reassess-worker-$i.log" &
        WORKER_PIDS+=($!)
    done
    for i in $(seq "$procs"); do
        for _ in $(seq 100); do grep -q "running jobs" "$WORK/reassess-worker-$i.log" && break; sleep 0.1; done
    done
    local token; token=$(sign_in)
    local type_id; type_id=$(curl -fsS -H "Authorization: Bearer $token" "http://127.0.0.1:$PORT/api/pump-types" | jq '.[0].id')
    local t0 t1 job state
    t0=$(date +%s.%N)
    job=$(curl -fsS -H "Authorization: Bearer $token" -H 'Content-Type: application/json' \
        -d "{\"kind\":\"reassess\",\"pump_type_id\":$type_id}" "http://127.0.0.1:$PORT/api/jobs" | jq .id)
    while :; do
        state=$(curl -fsS -H "Authorization: Bearer $token" "http://127.0.0.1:$PORT/api/jobs/$job" | jq -r .state)
        case $state in succeeded|failed|cancelled) break ;; esac
        sleep 0.1
    done
    t1=$(date +%s.%N)
    local result; result=$(curl -fsS -H "Authorization: Bearer $token" "http://127.0.0.1:$PORT/api/jobs/$job" |
        jq -c '{state, message, assessed: .result.assessed, failed: (.result.failed | length), parts: .result.parts}')
    local tests; tests=$(sql "$backend" "$name" "SELECT count(*) FROM step_tests")
    local once; once=$(sql "$backend" "$name" "SELECT count(DISTINCT test_id) || ' tests, ' || count(*) || ' estimates' FROM assessments WHERE job_id = $job")
    local server_side; server_side=$(sql "$backend" "$name" "SELECT created_at || ' → ' || finished_at FROM jobs WHERE id = $job")
    local by_worker; by_worker=$(sql "$backend" "$name" "SELECT count(*) FROM jobs WHERE parent_id = $job AND attempts > 1")
    local wall; wall=$(awk -v a="$t0" -v b="$t1" 'BEGIN {printf "%.2f", b - a}')
    echo "   $backend, $procs worker process(es) × --workers $slots, run $run: $wall s from the POST to $state" \
        "($(awk -v n="$tests" -v w="$wall" 'BEGIN {printf "%.0f", n / w}') tests/s); $result; stored: $once;" \
        "job row $server_side; parts retried: $by_worker; load after $(cut -d' ' -f1-3 /proc/loadavg)"
    echo "$backend $procs $slots $run $wall $tests" >>"$WORK/reassess-times.txt"
    stop_all
}

reassess() {
    machine
    : >"$WORK/reassess-times.txt"
    local backend procs slots run
    for backend in $BACKENDS; do
        echo "== $backend: re-assessing $(sql "$backend" "reassess${REASSESS_PUMPS}" "SELECT count(*) FROM step_tests") tests of" \
            "$(sql "$backend" "reassess${REASSESS_PUMPS}" "SELECT count(*) FROM pumps") pumps (the server: --workers 0)"
        for slots in $WORKER_SLOTS; do
            for run in $(seq "$RUNS"); do
                for procs in $PROCESSES; do reassess_once "$backend" "$procs" "$slots" "$run"; done
            done
        done
    done
    echo "== ratios (the mean wall time of one process over that of two, per store and --workers):"
    awk '{k = $1 " --workers " $3; t[k, $2] += $5; n[k, $2]++; keys[k] = 1}
         END {for (k in keys) if (n[k, 1] && n[k, 2])
             printf "   %s: %.2f s / %.2f s = %.2f\n", k, t[k, 1] / n[k, 1], t[k, 2] / n[k, 2], (t[k, 1] / n[k, 1]) / (t[k, 2] / n[k, 2])}' \
        "$WORK/reassess-times.txt"
}

case ${1:-} in
    pg-start) pg_start ;;
    pg-stop) pg_stop ;;
    seed)
        [[ -x $SEED ]] || { echo "scale.sh: no $SEED (cargo build --release -p pumpwatch-server --example seed_fleet)" >&2; exit 2; }
        [[ $BACKENDS == *postgres* ]] && pg_start
        for backend in $BACKENDS; do
            seed_one "$backend" "reassess${REASSESS_PUMPS}" "$REASSESS_PUMPS"
            seed_one "$backend" "fleet${FLEET_PUMPS}" "$FLEET_PUMPS"
        done ;;
    fleet | reassess | pages)
        for tool in "$OHA" curl jq sqlite3 psql; do
            command -v "$tool" >/dev/null || { echo "scale.sh: $tool is not on PATH" >&2; exit 2; }
        done
        [[ -x $BIN ]] || { echo "scale.sh: no $BIN (cargo build --release -p pumpwatch-server)" >&2; exit 2; }
        [[ $BACKENDS == *postgres* ]] && pg_start
        "$1" ;;
    *) echo "usage: tests/bench/scale.sh seed|fleet|reassess|pages|pg-start|pg-stop (settings: see its head)" >&2; exit 2 ;;
esac
