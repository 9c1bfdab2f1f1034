#!/usr/bin/env bash
# Single-case latency while studies run (a measurement, not a test): starts the release server
# on loopback with the settings in the environment (e.g. SHAFTSLAM__STUDIES__NICE=0,
# SHAFTSLAM__STUDIES__THREADS=1, SHAFTSLAM__JOBS__NICE=0, ...), measures uncached distinct
# single cases with wrk (DURATION, default 8s; CONNECTIONS, default 1: one request at a time,
# so the figures are latency, not saturation) first on an idle server,
# then while study load runs: one large sweep job after another (20 000 events each) and, at
# the same time, one synchronous 16 000-event sweep after another. Prints p50/p90/p99 and
# requests/s of both runs; the server is stopped at the end. wrk: see scripts/loadtest.sh.
#   scripts/starvation.sh
#   SHAFTSLAM__STUDIES__NICE=0 SHAFTSLAM__JOBS__NICE=0 scripts/starvation.sh   # the old priority
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
DURATION="${DURATION:-8s}"
CONNECTIONS="${CONNECTIONS:-1}"
PORT="${PORT:-18081}"
ADDR="127.0.0.1:$PORT"
work="$root/target/starvation"
mkdir -p "$work"
command -v wrk >/dev/null 2>&1 || { echo "wrk is missing (scripts/loadtest.sh installs it)" >&2; exit 1; }

cargo build --release --quiet --bin shaftslam
SHAFTSLAM__LOG__LEVEL=warn SHAFTSLAM__JOBS__DATA_DIR="" SHAFTSLAM__JOBS__MAX_ACTIVE=1000 \
    "$root/target/release/shaftslam" serve --bind "$ADDR" >"$work/server.log" 2>&1 &
server=$!
loaders=()
cleanup() {
    for p in "${loaders[@]}"; do kill "$p" 2>/dev/null || true; done
    kill "$server" 2>/dev/null || true
    wait 2>/dev/null || true
}
trap cleanup EXIT
for _ in $(seq 100); do
    curl -fsS "http://$ADDR/healthz" >/dev/null 2>&1 && break
    sleep 0.1
done

cat >"$work/distinct.lua" <<'LUA'
wrk.method = "POST"
wrk.headers["Content-Type"] = "application/json"
function setup(thread) thread:set("seed", math.random(1, 1000000000)) end
function init(args) math.randomseed(seed or os.time()) end
request = function()
  local body = string.format(
    '{"dimensionless": {"r": 61.663, "k_bar": 4.812, "p": 0.5, "v_bar": 0.3187, "xi0": %.15f, "y_dot0": %.15f}, "history": {"points": 0}}',
    0.05 + 0.9 * math.random(), 1.0 + 4.0 * math.random())
  return wrk.format(nil, nil, nil, body)
end
LUA

base='{"dimensionless": {"r": 61.663, "k_bar": 4.812, "v_bar": 0.3187, "y_dot0": 3.41}}'
# Distinct studies (a new p family each time), so none is answered from the cache.
job_loop() {
    local i=0
    while :; do
        i=$((i + 1))
        local loc
        loc="$(curl -fsS -D - -o /dev/null -H 'content-type: application/json' \
            -d "{\"base\": $base, \"p_values\": [0.$i, 0.5$i], \"xi0\": {\"start\": 0, \"stop\": 0.9999, \"step\": 0.0001}, \"async\": true}" \
            "http://$ADDR/v1/studies/impact-sweep" | awk 'tolower($1) == "location:" {print $2}' | tr -d '\r')"
        while curl -fsS "http://$ADDR$loc" | grep -q '"state":"\(queued\|running\)"'; do sleep 0.2; done
    done
}
sync_loop() {
    local i=0
    while :; do
        i=$((i + 1))
        curl -fsS -o /dev/null -H 'content-type: application/json' \
            -d "{\"base\": $base, \"p_values\": [0.7$i, 0.8$i], \"xi0\": {\"start\": 0, \"stop\": 0.9999, \"step\": 0.000125}}" \
            "http://$ADDR/v1/studies/impact-sweep" || sleep 0.2
    done
}

measure() { # label
    local out
    out="$(wrk -t1 -c"$CONNECTIONS" -d"$DURATION" --latency -s "$work/distinct.lua" "http://$ADDR/v1/simulations")"
    pct() { awk -v p="$1" '$1 == p {print $2}' <<<"$out"; }
    printf '%-22s %9s %9s %9s %10s\n' "$1" "$(pct 50%)" "$(pct 90%)" "$(pct 99%)" \
        "$(awk '/^Requests\/sec:/ {print $2}' <<<"$out")"
}

echo "settings: $(env | grep '^SHAFTSLAM__' | sort | tr '\n' ' ')"
echo "wrk -t1 -c$CONNECTIONS -d$DURATION, uncached distinct single cases; $(nproc) cores; load average before: $(cut -d' ' -f1-3 /proc/loadavg)"
printf '%-22s %9s %9s %9s %10s\n' "" "p50" "p90" "p99" "req/s"
measure "idle server"
job_loop >/dev/null 2>&1 & loaders+=($!)
sync_loop >/dev/null 2>&1 & loaders+=($!)
sleep 1
measure "while studies run"
metrics="$(curl -fsS "http://$ADDR/metrics")"
echo "studies finished meanwhile: $(awk '/^shaftslam_studies_total/ {n += $2} END {print n + 0}' <<<"$metrics"); load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
