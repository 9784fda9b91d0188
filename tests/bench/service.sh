#!/usr/bin/env bash
# The service benchmarks of BENCHMARKS.md ("The service"), end to end, on a release build:
#
#   (a) GET /api/fleet at a fixed rate (oha) — p50 / p99 / max latency and errors, once with no
#       minute boundary inside the run and once across one (the token's last-use write);
#   (b) upload-to-assessment of 10 s, 5 kHz rig logs, one at a time — server-side, from the
#       upload request's arrival (the server's request trace) to the assessment job's end
#       (jobs.finished_at), median and max;
#   (c) concurrent uploads of distinct rig logs — every one 2xx, every assessment job succeeded;
#   (d) the server's resident memory (VmRSS, VmHWM) after the load.
#
# Usage, from the workspace root:
#
#   cargo build --release -p pumpwatch-server
#   cargo run --release -p pumpwatch-server --example seed_fleet -- \
#       --database sqlite:/tmp/bench/pw.db --pumps 1000 --tests 20 --admin-password bench-password
#   tests/bench/service.sh
#
# The seeded database is never changed: each run serves a fresh copy of it (WORK/run.db).
# Needs: oha (`cargo install oha`), curl, jq, sqlite3. Settings from the environment:
set -euo pipefail

BIN=${BIN:-target/release/pumpwatch}
SEED_DB=${SEED_DB:-/tmp/bench/pw.db}
WORK=${WORK:-/tmp/bench/run}
PORT=${PORT:-18080}
ADMIN_USER=${ADMIN_USER:-admin}
ADMIN_PASSWORD=${ADMIN_PASSWORD:-bench-password}
RATE=${RATE:-200}              # (a) requests per second
DURATION=${DURATION:-30s}      # (a) how long
UPLOADS=${UPLOADS:-12}         # (b) sequential uploads
CONCURRENT=${CONCURRENT:-20}   # (c) simultaneous uploads
WORKERS=${WORKERS:-2}          # the server's job workers
OHA=${OHA:-oha}

for tool in "$OHA" curl jq sqlite3; do
    command -v "$tool" >/dev/null || { echo "service.sh: $tool is not on PATH" >&2; exit 2; }
done
[[ -x $BIN ]] || { echo "service.sh: no $BIN (cargo build --release -p pumpwatch-server)" >&2; exit 2; }
[[ -f $SEED_DB ]] || { echo "service.sh: no $SEED_DB (seed it with the seed_fleet example, above)" >&2; exit 2; }

mkdir -p "$WORK"
rm -f "$WORK"/run.db "$WORK"/run.db-wal "$WORK"/run.db-shm "$WORK"/*.csv "$WORK"/*.json
DB="$WORK/run.db"
sqlite3 "$SEED_DB" ".backup '$DB'"
BASE="http://127.0.0.1:$PORT"

echo "== machine: $(nproc) cores, $(uname -m), $(date -u +%Y-%m-%dT%H:%M:%SZ)"
echo "== database: $SEED_DB ($(du -h "$SEED_DB" | cut -f1)): $(sqlite3 "$DB" \
    "SELECT (SELECT count(*) FROM pumps) || ' pumps, ' || (SELECT count(*) FROM step_tests) ||
            ' tests, ' || (SELECT count(*) FROM assessments) || ' assessments'")"

# The server, with its request trace (tower_http at debug: one line at each request's start).
RUST_LOG="info,sqlx=warn,diffsol=warn,tower_http=debug" \
    "$BIN" serve --addr "127.0.0.1:$PORT" --database "sqlite:$DB" --static-dir static \
    --workers "$WORKERS" 2>"$WORK/server.log" &
PID=$!
stop_server() {
    if kill -0 "$PID" 2>/dev/null; then
        kill -TERM "$PID"
        wait "$PID" || true
    fi
}
trap stop_server EXIT
for _ in $(seq 100); do
    curl -fsS "$BASE/healthz" >/dev/null 2>&1 && break
    kill -0 "$PID" 2>/dev/null || { echo "the server ended:" >&2; cat "$WORK/server.log" >&2; exit 1; }
    sleep 0.1
done
rss() { awk '/^VmRSS|^VmHWM/ {printf "%s %.1f MB  ", $1, $2 / 1024}' "/proc/$PID/status"; echo; }
echo "== server pid $PID on $BASE, $WORKERS job workers; at start: $(rss)"

# Sign in, and a token for the load tool and the uploads.
CSRF=$(curl -fsS -c "$WORK/cookies" -H 'Content-Type: application/json' \
    -d "{\"username\":\"$ADMIN_USER\",\"password\":\"$ADMIN_PASSWORD\"}" \
    "$BASE/api/auth/login" | jq -r .csrf_token)
TOKEN=$(curl -fsS -b "$WORK/cookies" -H "X-CSRF-Token: $CSRF" -H 'Content-Type: application/json' \
    -d '{"name":"service.sh"}' "$BASE/api/tokens" | jq -r .token)
AUTH="Authorization: Bearer $TOKEN"
ACTIVE=$(curl -fsS -H "$AUTH" "$BASE/api/pump-types" | jq -r '.[0].active_estimator_id')
[[ $ACTIVE != null ]] || { echo "the seeded pump type has no active estimator" >&2; exit 1; }

# (a) The fleet summary at a fixed rate, twice: once starting just after a minute boundary (no
# boundary inside the run), once starting 15 s before one. At the first request of a minute the
# token's `last_used_at` is written (auth/extract.rs: last use to the minute); that write, and
# the requests that each write it before the first one commits, fall inside the second run.
curl -fsS -H "$AUTH" "$BASE/api/fleet" -o "$WORK/fleet.json"
echo "== (a) GET /api/fleet: $(jq '.pumps | length' "$WORK/fleet.json") pumps, $(stat -c %s "$WORK/fleet.json") bytes," \
    "counts $(jq -c '.counts.all' "$WORK/fleet.json")"
for _ in $(seq 20); do curl -fsS -o /dev/null -H "$AUTH" "$BASE/api/fleet"; done
wait_until_second() { # wait_until_second S: sleep until the wall clock's seconds are S
    local now; now=$(date +%S.%N)
    sleep "$(awk -v n="$now" -v s="$1" 'BEGIN {w = s - n; if (w < 0) w += 60; print w}')"
}
fleet_load() { # fleet_load NAME: one oha run, its figures, and the server's slow answers
    local from; from=$(($(wc -l <"$WORK/server.log") + 1))
    local started; started=$(date -u +%H:%M:%S)
    "$OHA" -z "$DURATION" -q "$RATE" --latency-correction -w --no-tui --output-format json \
        -H "$AUTH" "$BASE/api/fleet" >"$WORK/oha-$1.json"
    jq -r --arg rate "$RATE" --arg d "$DURATION" --arg t "$started" '
        def ms: . * 1000 | . * 100 | round / 100;
        "   \($rate)/s for \($d) from \($t) UTC: \(.summary.requestsPerSec | round) req/s;" +
        " p50 \(.latencyPercentiles.p50 | ms) ms, p90 \(.latencyPercentiles.p90 | ms) ms," +
        " p99 \(.latencyPercentiles.p99 | ms) ms, p99.9 \(.latencyPercentiles["p99.9"] | ms) ms," +
        " max \(.summary.slowest | ms) ms; success rate \(.summary.successRate);" +
        " status codes \(.statusCodeDistribution | tostring); errors \(.errorDistribution | tostring)"' \
        "$WORK/oha-$1.json"
    tail -n +"$from" "$WORK/server.log" | grep 'uri=/api/fleet ' | grep -o 'latency=[0-9]* ms' |
        awk '{split($1, a, "="); n++; if (a[2] >= 20) slow++} END {
            printf "   server side: %d answers, %d of them took 20 ms or more\n", n, slow}'
}
wait_until_second 1
curl -fsS -o /dev/null -H "$AUTH" "$BASE/api/fleet"   # this minute's last-use write, before the run
wait_until_second 3
fleet_load steady
wait_until_second 45
fleet_load minute
echo "   after (a): $(rss)"

# Rig logs: 10 s at 5 kHz (4 rising and 4 falling steps: the default 5 need 10.55 s), each with
# its own seed (distinct bytes).
make_log() { "$BIN" rig --r-slope-factor "$2" --seed "$1" --steps 4 --duration 10 --rate 5000 \
    --out "$WORK/log10s-$1.csv" >/dev/null 2>&1; }
for i in $(seq "$UPLOADS"); do make_log "$i" 1.0; done
for i in $(seq 101 $((100 + CONCURRENT))); do make_log "$i" "0.$((60 + i % 30))"; done
echo "   rig logs: $(stat -c %s "$WORK/log10s-1.csv") bytes each ($(($(wc -l <"$WORK/log10s-1.csv") - 4)) rows)"

upload() { # upload FILE SERIAL → prints "http_code job_id"
    curl -sS -o "$WORK/up-$(basename "$1" .csv).json" -w '%{http_code}' -H "$AUTH" \
        -F "file=@$1" -F "serial=$2" -F "operator=service.sh" "$BASE/api/tests"
    echo " $(jq -r '.job_id // "none"' "$WORK/up-$(basename "$1" .csv).json" 2>/dev/null || echo none)"
}
wait_job() { # wait_job ID → prints its final state
    local state
    for _ in $(seq 1200); do
        state=$(curl -fsS -H "$AUTH" "$BASE/api/jobs/$1" | jq -r .state)
        case $state in succeeded|failed|cancelled) echo "$state"; return;; esac
        sleep 0.02
    done
    echo timeout
}
# Server-side times of the assess jobs whose ids are given, in ms: from the upload request's
# arrival (its `started processing request` trace line, matched in order) to the job's end.
job_times() { # job_times FIRST_TRACE_LINE ID...
    local first=$1; shift
    local ids; ids=$(IFS=,; echo "$*")
    grep 'uri=/api/tests ' "$WORK/server.log" | grep 'started processing request' | tail -n +"$first" |
        awk '{print $1}' | head -n $# >"$WORK/arrivals.txt"
    sqlite3 -separator ' ' "$DB" "SELECT j.id, j.created_at, j.started_at, j.finished_at, j.state
        FROM jobs j WHERE j.id IN ($ids) ORDER BY j.id" >"$WORK/jobs.txt"
    paste -d ' ' "$WORK/arrivals.txt" "$WORK/jobs.txt" | while read -r arrival id created started finished state; do
        sqlite3 "$DB" "SELECT printf('%d %s %.1f %.1f %.1f %.1f', $id, '$state',
            (julianday('$finished') - julianday('${arrival}')) * 86400000,
            (julianday('$created') - julianday('${arrival}')) * 86400000,
            (julianday('$started') - julianday('$created')) * 86400000,
            (julianday('$finished') - julianday('$started')) * 86400000)"
    done
}
stats() { # stats COLUMN < rows → "median M, max X (n N)"
    awk -v c="$1" '{print $c}' | sort -g | awk '{v[NR]=$1} END {
        m = (NR % 2) ? v[(NR+1)/2] : (v[NR/2] + v[NR/2+1]) / 2;
        printf "median %.1f ms, min %.1f, max %.1f (n %d)", m, v[1], v[NR], NR}'
}

# (b) One upload at a time, each waited for.
TRACE0=$(($(grep 'uri=/api/tests ' "$WORK/server.log" | grep -c 'started processing request' || true) + 1))
IDS=()
for i in $(seq "$UPLOADS"); do
    read -r code job <<<"$(upload "$WORK/log10s-$i.csv" "PW-B$(printf %05d "$i")")"
    [[ $code == 201 && $job != none ]] || { echo "upload $i: HTTP $code, job $job" >&2; exit 1; }
    [[ $(wait_job "$job") == succeeded ]] || { echo "job $job did not succeed" >&2; exit 1; }
    IDS+=("$job")
done
job_times "$TRACE0" "${IDS[@]}" >"$WORK/b.txt"
echo "== (b) upload → assessment, $UPLOADS sequential uploads of a 10 s, 5 kHz log (server-side):"
echo "   arrival → job finished: $(stats 3 <"$WORK/b.txt")"
echo "   of which arrival → stored and queued (the request): $(stats 4 <"$WORK/b.txt")"
echo "   queued → claimed: $(stats 5 <"$WORK/b.txt")"
echo "   claimed → finished (the assessment): $(stats 6 <"$WORK/b.txt")"
echo "   client side, curl's total of one upload request: $(curl -sS -o /dev/null -w '%{time_total}' \
    -H "$AUTH" -F "file=@$WORK/log10s-1.csv" -F "serial=PW-B00001" "$BASE/api/tests") s (a repeated upload, 200)"

# (c) Concurrent uploads of distinct logs to distinct pumps.
TRACE0=$(($(grep 'uri=/api/tests ' "$WORK/server.log" | grep -c 'started processing request' || true) + 1))
T0=$(date +%s.%N)
UPLOADERS=()
for i in $(seq 101 $((100 + CONCURRENT))); do
    upload "$WORK/log10s-$i.csv" "PW-B$(printf %05d "$i")" >"$WORK/c-$i.txt" &
    UPLOADERS+=($!)
done
wait "${UPLOADERS[@]}"
T1=$(date +%s.%N)
CODES=$(cat "$WORK"/c-*.txt | awk '{print $1}' | sort | uniq -c | awk '{printf "%s×%s ", $1, $2}')
mapfile -t CJOBS < <(cat "$WORK"/c-*.txt | awk '$2 != "none" {print $2}' | sort -n)
STATES=$(for j in "${CJOBS[@]}"; do wait_job "$j"; done | sort | uniq -c | awk '{printf "%s×%s ", $1, $2}')
T2=$(date +%s.%N)
secs() { awk -v a="$1" -v b="$2" 'BEGIN {printf "%.2f", b - a}'; }
echo "== (c) $CONCURRENT concurrent uploads: HTTP ${CODES}(all answered in $(secs "$T0" "$T1") s);" \
    "jobs: ${STATES}(all done $(secs "$T0" "$T2") s after the first request was sent)"
# Arrival order is not job order under concurrency: per job, the arrival of its own request is
# not known, so these use the earliest arrival of the batch (an upper bound per job).
grep 'uri=/api/tests ' "$WORK/server.log" | grep 'started processing request' | tail -n +"$TRACE0" |
    awk 'NR == 1 {print $1}' >"$WORK/first.txt"
FIRST=$(cat "$WORK/first.txt")
sqlite3 -separator ' ' "$DB" "SELECT printf('%.1f', (julianday(finished_at) - julianday('$FIRST')) * 86400000),
        printf('%.1f', (julianday(finished_at) - julianday(started_at)) * 86400000)
    FROM jobs WHERE id IN ($(IFS=,; echo "${CJOBS[*]}"))" >"$WORK/c.txt"
echo "   first arrival → each job finished: $(stats 1 <"$WORK/c.txt")"
echo "   claimed → finished per job: $(stats 2 <"$WORK/c.txt")"
[[ ${#CJOBS[@]} -eq $CONCURRENT ]] && ! grep -qv '^201 ' "$WORK"/c-*.txt ||
    { echo "not every upload was a 201 with a job" >&2; exit 1; }
[[ $STATES == "${CONCURRENT}×succeeded " ]] || { echo "not every assessment job succeeded" >&2; exit 1; }

# (d) Memory after the load, and the fleet once more (the caches warm, the writers done).
echo "== (d) memory after the load: $(rss)"
"$OHA" -z 10s -q "$RATE" --latency-correction -w --no-tui --output-format json \
    -H "$AUTH" "$BASE/api/fleet" >"$WORK/oha-after.json"
jq -r '"   GET /api/fleet again, 10 s: p50 \(.latencyPercentiles.p50 * 1000 | . * 100 | round / 100) ms," +
    " p99 \(.latencyPercentiles.p99 * 1000 | . * 100 | round / 100) ms, max \(.summary.slowest * 1000 | . * 100 | round / 100) ms," +
    " status codes \(.statusCodeDistribution | tostring)"' "$WORK/oha-after.json"
echo "   memory now: $(rss)"
stop_server
trap - EXIT
echo "== server stopped; its log: $WORK/server.log"
