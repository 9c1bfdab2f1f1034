#!/usr/bin/env bash
# Benchmark of the shared deployment (several replicas on one Redis; a measurement, not a
# test). Starts its own redis-server on loopback (no persistence, a scratch directory under
# target/) and release servers on loopback, and measures
#   1. cache hits: wrk against server E (embedded, no Redis: the in-process hit) and against
#      replica B (Redis: the hit read from Redis, the case computed on replica A), runs
#      alternated E, B, E, B, ... (ROUNDS pairs);
#   2. jobs: one ~50 000-event parametric study (async), from the 202 to state "succeeded"
#      (polled every POLL_S over one keep-alive connection), on the embedded server against
#      one Redis replica at each chunk size of CHUNKS, alternated, JOB_ROUNDS rounds; then one
#      job per chunk size with Redis's command counts (INFO commandstats); then on 2 and 3
#      replicas (REPLICAS) at each of MULTI_CHUNKS, next to the embedded server with two job
#      threads, MULTI_ROUNDS rounds.
# Every study is a new one (its first parameter value moves by one each run), so none is a
# cache hit. Each wrk run is bounded (DURATION), each job by JOB_TIMEOUT_S; every process
# started here is stopped at the end. Needs redis-server, wrk (scripts/loadtest.sh installs
# it), curl and python3.
#   scripts/shared-bench.sh                                   # everything (~3 minutes)
#   PART=cache ROUNDS=5 scripts/shared-bench.sh               # only 1.
#   PART=jobs JOB_ROUNDS=5 CHUNKS="2000 8000" scripts/shared-bench.sh   # only 2.
#   CACHE_REQUEST=get scripts/shared-bench.sh                 # 1. with GET /v1/simulations/{id}
#   SHAFTSLAM_BIN=path/to/shaftslam scripts/shared-bench.sh   # another binary (no build)
# Ports: servers from PORT (18300) up, Redis on REDIS_PORT (16390); WORK_DIR for the logs.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
PART="${PART:-all}"                   # cache | jobs | all
DURATION="${DURATION:-10s}"
THREADS="${THREADS:-2}"
CONNECTIONS="${CONNECTIONS:-16}"
ROUNDS="${ROUNDS:-3}"
CACHE_REQUEST="${CACHE_REQUEST:-post}" # post: POST /v1/simulations; get: GET /v1/simulations/{id}
JOB_ROUNDS="${JOB_ROUNDS:-5}"
CHUNKS="${CHUNKS:-500 2000 8000 32000 100000}"  # 100000: the whole study in one chunk
REPLICAS="${REPLICAS:-2 3}"
MULTI_CHUNKS="${MULTI_CHUNKS:-2000 8000}"
MULTI_ROUNDS="${MULTI_ROUNDS:-3}"
POINTS="${POINTS:-54}"                # 54 masses x 4 p x (200 + ~30) ~ 50 000 events
SCAN_POINTS="${SCAN_POINTS:-200}"
POLL_S="${POLL_S:-0.02}"
JOB_TIMEOUT_S="${JOB_TIMEOUT_S:-120}"
PORT="${PORT:-18300}"                 # servers on PORT, PORT+1, ...
REDIS_PORT="${REDIS_PORT:-16390}"
work="${WORK_DIR:-$root/target/shared-bench}"   # logs, wrk outputs, the scratch Redis
mkdir -p "$work"

if [ -n "${SHAFTSLAM_BIN:-}" ]; then
    bin="$SHAFTSLAM_BIN"
else
    bin="$root/target/release/shaftslam"
    [ -x "$bin" ] || cargo build --release --quiet --bin shaftslam
fi
for tool in redis-server redis-cli wrk curl python3; do
    command -v "$tool" >/dev/null 2>&1 || { echo "$tool is missing" >&2; exit 1; }
done

pids=()
cleanup() {
    for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
    wait 2>/dev/null || true
}
trap cleanup EXIT

rm -rf "$work/redis" && mkdir -p "$work/redis"
redis-server --port "$REDIS_PORT" --bind 127.0.0.1 --save "" --appendonly no --dir "$work/redis" \
    >"$work/redis.log" 2>&1 &
pids+=($!)
for _ in $(seq 50); do redis-cli -p "$REDIS_PORT" ping >/dev/null 2>&1 && break; sleep 0.1; done
rcli() { redis-cli -p "$REDIS_PORT" "$@"; }
rcli ping >/dev/null
REDIS_URL="redis://127.0.0.1:$REDIS_PORT/0"

next_port="$PORT"
started_pid=
# start NAME [VAR=VALUE...]: a server on the next port, settings from the arguments; waits
# for its start line; the port is in $last_port and the pid in $started_pid.
start() {
    local name="$1"
    shift
    last_port="$next_port"
    next_port=$((next_port + 1))
    env SHAFTSLAM__SERVER__BIND="127.0.0.1:$last_port" SHAFTSLAM__LOG__FORMAT=json \
        SHAFTSLAM__LOG__LEVEL="warn,shaftslam::service::startup=info" SHAFTSLAM__JOBS__DATA_DIR="" \
        SHAFTSLAM__POOL__QUEUE=4096 SHAFTSLAM__JOBS__MAX_ACTIVE=1000 "$@" \
        "$bin" serve >"$work/$name.log" 2>&1 &
    started_pid=$!
    pids+=("$started_pid")
    for _ in $(seq 100); do
        grep -q '"shaftslam serving' "$work/$name.log" 2>/dev/null && break
        sleep 0.05
    done
    grep -q "\"addr\":\"127.0.0.1:$last_port\"" "$work/$name.log" || { echo "$name did not start" >&2; cat "$work/$name.log" >&2; exit 1; }
}
stop() { # PID...
    for p in "$@"; do kill "$p" 2>/dev/null || true; wait "$p" 2>/dev/null || true; done
}
median() { sort -g | awk '{v[NR] = $1} END { if (NR == 0) print "-"; else if (NR % 2) print v[(NR + 1) / 2]; else print (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }
# wrk's latency ("812.00us", "1.20ms", "2.01s") in ms.
to_ms() { awk '{ v = $1; if (v ~ /us$/) { sub(/us$/, "", v); v /= 1000 } else if (v ~ /ms$/) { sub(/ms$/, "", v) } else if (v ~ /s$/) { sub(/s$/, "", v); v *= 1000 } printf "%.3f\n", v }'; }

echo "shared-deployment benchmark on $(nproc) cores, load average $(cut -d" " -f1-3 /proc/loadavg) at the start"

# ---------------------------------------------------------------- 1. cache hits
cache_part() {
    echo
    echo "== 1. cache hits: wrk -t$THREADS -c$CONNECTIONS -d$DURATION --latency, $CACHE_REQUEST, E (in-process) vs B (through Redis, computed on A)"
    local e a b
    start E; e=$started_pid; local port_e=$last_port
    start A SHAFTSLAM__REDIS__URL="$REDIS_URL"; a=$started_pid; local port_a=$last_port
    start B SHAFTSLAM__REDIS__URL="$REDIS_URL"; b=$started_pid; local port_b=$last_port
    local body='{"dimensionless": {"r": 61.663, "k_bar": 4.812, "p": 0.5, "v_bar": 0.3187, "xi0": 0.5, "y_dot0": 3.41}, "history": {"points": 0}}'
    local id
    id="$(curl -fsS -H 'content-type: application/json' -d "$body" "http://127.0.0.1:$port_e/v1/simulations" | python3 -c 'import json,sys; print(json.load(sys.stdin)["id"])')"
    curl -fsS -o /dev/null -H 'content-type: application/json' -d "$body" "http://127.0.0.1:$port_a/v1/simulations"
    local check
    check="$(curl -fsS -D - -o /dev/null -H 'content-type: application/json' -d "$body" "http://127.0.0.1:$port_b/v1/simulations" | tr -d '\r' | awk 'tolower($1) == "x-cache:" {print $2}')"
    echo "first request to B: x-cache: $check (A computed it); id $id"
    [ "$check" = hit ] || { echo "B did not hit the shared cache" >&2; exit 1; }
    local script="$work/hit.lua" path=/v1/simulations
    if [ "$CACHE_REQUEST" = get ]; then
        path="/v1/simulations/$id"
        : >"$script"
    else
        printf 'wrk.method = "POST"\nwrk.headers["Content-Type"] = "application/json"\nwrk.body = [[%s]]\n' "$body" >"$script"
    fi
    local results="$work/cache.txt"
    : >"$results"
    local r server port out
    for r in $(seq "$ROUNDS"); do
        for server in E B; do
            if [ "$server" = E ]; then port=$port_e; else port=$port_b; fi
            out="$(wrk -t"$THREADS" -c"$CONNECTIONS" -d"$DURATION" --latency -s "$script" "http://127.0.0.1:$port$path")"
            echo "$out" >"$work/cache.$server.$r.wrk.txt"
            local rps p50 p99 non2xx
            rps="$(awk '/^Requests\/sec:/ {print $2}' <<<"$out")"
            p50="$(awk '$1 == "50%" {print $2}' <<<"$out" | to_ms)"
            p99="$(awk '$1 == "99%" {print $2}' <<<"$out" | to_ms)"
            non2xx="$(awk '/Non-2xx or 3xx responses:/ {print $5}' <<<"$out")"
            printf '%s %s %s %s %s %s\n' "$server" "$r" "$rps" "$p50" "$p99" "${non2xx:-0}" | tee -a "$results"
        done
    done
    printf '%-8s %5s %12s %10s %10s %8s\n' server round req/s p50_ms p99_ms non-2xx
    awk '{printf "%-8s %5s %12s %10s %10s %8s\n", $1, $2, $3, $4, $5, $6}' "$results"
    local me mb
    me="$(awk '$1 == "E" {print $3}' "$results" | median)"
    mb="$(awk '$1 == "B" {print $3}' "$results" | median)"
    echo "medians: E $me req/s, p50 $(awk '$1 == "E" {print $4}' "$results" | median) ms, p99 $(awk '$1 == "E" {print $5}' "$results" | median) ms;" \
        "B $mb req/s, p50 $(awk '$1 == "B" {print $4}' "$results" | median) ms, p99 $(awk '$1 == "B" {print $5}' "$results" | median) ms"
    echo "ratio of medians B/E: $(awk -v b="$mb" -v e="$me" 'BEGIN {printf "%.3f", b / e}');" \
        "pairwise B/E: $(awk '$1 == "E" {e[$2] = $3} $1 == "B" {b[$2] = $3} END {for (r in e) if (r in b) printf "%.3f ", b[r] / e[r]}' "$results")"
    echo "Redis commands while serving (A and B): $(rcli info commandstats | tr -d '\r' | grep -E '^cmdstat_get:' || true)"
    stop "$e" "$a" "$b"
    rcli flushall >/dev/null
}

# ---------------------------------------------------------------- 2. jobs
cat >"$work/job.py" <<'PY'
# job.py PORT START POINTS SCAN_POINTS POLL_S TIMEOUT_S: submits one async parametric study,
# polls its job over one keep-alive connection until it ends; prints
# wall_s elapsed_s events_done events_expected result_events polls state job_id
import http.client, json, sys, time
port, start, points, scan, poll, timeout = sys.argv[1], float(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]), float(sys.argv[5]), float(sys.argv[6])
body = {"base": {"physical": {"effective_mass_kg": 6950, "span_m": 6.1, "youngs_modulus_pa": 2.0e11,
        "area_m2": 7.213e-3, "midspan_stiffness_n_per_m": 427000, "bunton_stiffness_n_per_m": 2.633e7,
        "axial_spring_stiffness_n_per_m": 4.9145e7, "hoisting_speed_m_s": 15.24, "impact_velocity_m_s": 1.0}},
        "parameter": "effective_mass_kg", "values": {"start": start, "stop": 12000, "points": points},
        "p_values": [0, 0.3, 0.6, 0.9], "targets": ["bunton_force"], "search": {"scan_points": scan}, "async": True}
c = http.client.HTTPConnection("127.0.0.1", int(port), timeout=10)
c.request("POST", "/v1/studies/parametric", json.dumps(body), {"content-type": "application/json"})
r = c.getresponse()
t0 = time.monotonic()
accepted = json.loads(r.read())
if r.status != 202:
    sys.exit(f"POST answered {r.status}: {accepted}")
loc = r.getheader("location")
polls, job = 0, accepted
while time.monotonic() - t0 < timeout:
    time.sleep(poll)
    c.request("GET", loc)
    job = json.loads(c.getresponse().read())
    polls += 1
    if job["state"] not in ("queued", "running"):
        break
wall = time.monotonic() - t0
events = "-"
if job["state"] == "succeeded":
    c.request("GET", loc + "/result")
    events = json.loads(c.getresponse().read()).get("events", "-")
p = job["progress"]
print(f"{wall:.3f} {p['elapsed_s']:.3f} {p['events_done']} {accepted['progress']['events_expected']} {events} {polls} {job['state']} {accepted['id']}")
PY

run_no=0
cpu_ticks() { # PID...: user + system CPU time of the processes, in clock ticks
    local t=0 p
    for p in "$@"; do t=$((t + $(awk '{print $14 + $15}' "/proc/$p/stat"))); done
    echo "$t"
}
# job LABEL PORT PID...: one new study on the server at PORT; appends a line to $work/jobs.txt
# (with the CPU seconds the servers PID... used meanwhile).
job() {
    run_no=$((run_no + 1))
    local label="$1" port="$2" out before after
    shift 2
    before="$(cpu_ticks "$@")"
    out="$(python3 "$work/job.py" "$port" "$((3000 + run_no))" "$POINTS" "$SCAN_POINTS" "$POLL_S" "$JOB_TIMEOUT_S")"
    after="$(cpu_ticks "$@")"
    printf '%-22s %s %s\n' "$label" "$out" "$(awk -v t=$((after - before)) -v hz="$(getconf CLK_TCK)" 'BEGIN {printf "%.2f", t / hz}')" \
        | tee -a "$work/jobs.txt"
}
summary() { # LABEL...: median wall and elapsed per label, ratio to the first label
    local base
    base="$(awk -v l="$1" '$1 == l {print $2}' "$work/jobs.txt" | median)"
    printf '%-22s %5s %10s %10s %8s %10s %12s\n' config runs wall_s elapsed_s ratio events_done server_cpu_s
    for l in "$@"; do
        local w e n d
        w="$(awk -v l="$l" '$1 == l {print $2}' "$work/jobs.txt" | median)"
        e="$(awk -v l="$l" '$1 == l {print $3}' "$work/jobs.txt" | median)"
        d="$(awk -v l="$l" '$1 == l {print $4}' "$work/jobs.txt" | median)"
        n="$(awk -v l="$l" '$1 == l' "$work/jobs.txt" | wc -l)"
        printf '%-22s %5s %10s %10s %8s %10s %12s\n' "$l" "$n" "$w" "$e" "$(awk -v w="$w" -v b="$base" 'BEGIN {printf "%.3f", w / b}')" "$d" \
            "$(awk -v l="$l" '$1 == l {print $10}' "$work/jobs.txt" | median)"
    done
}

jobs_part() {
    echo
    echo "== 2. jobs: parametric study, $POINTS values x 4 p, scan_points $SCAN_POINTS; from the 202 to \"succeeded\" (polled every ${POLL_S}s)"
    : >"$work/jobs.txt"
    local started=() labels=(embedded) ports=() c
    start embedded; started+=("$started_pid"); ports+=("$last_port")
    for c in $CHUNKS; do
        # One replica per chunk size, each with its own key prefix: they share the Redis, not work.
        start "chunk$c" SHAFTSLAM__REDIS__URL="$REDIS_URL" SHAFTSLAM__REDIS__KEY_PREFIX="bench$c" \
            SHAFTSLAM__REDIS__CHUNK_EVENTS="$c"
        started+=("$started_pid"); ports+=("$last_port"); labels+=("chunk$c")
    done
    echo "$(printf '%-22s' config) wall_s elapsed_s events_done events_expected result_events polls state job_id server_cpu_s"
    local r i
    for r in $(seq "$JOB_ROUNDS"); do
        for i in "${!labels[@]}"; do job "${labels[$i]}" "${ports[$i]}" "${started[$i]}"; done
    done
    echo
    summary "${labels[@]}"

    echo
    echo "-- Redis commands of one job per chunk size (INFO commandstats; includes the poller's"
    echo "   2 commands per poll, HGET + HVALS, and the idle replicas' blocking reads, 1 per second each)"
    for i in "${!labels[@]}"; do
        [ "${labels[$i]}" = embedded ] && continue
        rcli config resetstat >/dev/null
        job "${labels[$i]}-stats" "${ports[$i]}" "${started[$i]}" >/dev/null
        local id chunks
        id="$(tail -1 "$work/jobs.txt" | awk '{print $9}')"
        chunks="$(rcli hget "bench${labels[$i]#chunk}:job:$id" chunks)"
        echo "${labels[$i]}: $(tail -1 "$work/jobs.txt" | awk '{print "polls " $7 ", wall " $2 " s"}'), $chunks chunks:" \
            "$(rcli info commandstats | tr -d '\r' | sed -n 's/^cmdstat_\([a-z|]*\):calls=\([0-9]*\).*/\1=\2/p' | tr '\n' ' ')"
    done
    stop "${started[@]}"
    rcli flushall >/dev/null

    echo
    echo "-- several replicas on $(nproc) cores (one job thread each), against the embedded server with 2 job threads"
    local multi=(embedded2) mports=() mstarted=() mpids=() n
    start embedded2 SHAFTSLAM__JOBS__THREADS=2; mstarted+=("$started_pid"); mports+=("$last_port"); mpids+=("$started_pid")
    for c in $MULTI_CHUNKS; do
        for n in $REPLICAS; do
            local k port0= group=()
            for k in $(seq "$n"); do
                start "r${n}c${c}_$k" SHAFTSLAM__REDIS__URL="$REDIS_URL" SHAFTSLAM__REDIS__KEY_PREFIX="r${n}c${c}" \
                    SHAFTSLAM__REDIS__CHUNK_EVENTS="$c"
                mstarted+=("$started_pid"); group+=("$started_pid")
                [ -n "$port0" ] || port0=$last_port
            done
            multi+=("${n}replicas_chunk$c"); mports+=("$port0"); mpids+=("${group[*]}")
        done
    done
    for r in $(seq "$MULTI_ROUNDS"); do
        # shellcheck disable=SC2086 # the replicas' pids, split
        for i in "${!multi[@]}"; do job "${multi[$i]}" "${mports[$i]}" ${mpids[$i]}; done
    done
    echo
    summary embedded "${multi[@]}"
    stop "${mstarted[@]}"
}

case "$PART" in
    cache) cache_part ;;
    jobs) jobs_part ;;
    all) cache_part; jobs_part ;;
    *) echo "PART is cache, jobs or all" >&2; exit 1 ;;
esac
echo
echo "load average at the end: $(cut -d' ' -f1-3 /proc/loadavg)"
