#!/usr/bin/env bash
# Load benchmark of the HTTP service (not a test): starts the release server on loopback,
# drives it with wrk (Debian package `wrk`; the script installs it with apt-get when missing
# and it runs as root) and prints requests/s and latency percentiles for
#   1. cached, summary only        (the same case, history.points = 0)
#   2. cached, 200-point history   (the same case, history.points = 200)
#   3. uncached, distinct cases    (a new random case every request)
# Every run is bounded in time (DURATION, default 10s) and the server is stopped at the end.
#   scripts/loadtest.sh                 # defaults
#   DURATION=20s CONNECTIONS=64 THREADS=1 PORT=18080 scripts/loadtest.sh
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
DURATION="${DURATION:-10s}"
CONNECTIONS="${CONNECTIONS:-32}"
THREADS="${THREADS:-1}"
PORT="${PORT:-18080}"
ADDR="127.0.0.1:$PORT"
work="$root/target/loadtest"
mkdir -p "$work"

if ! command -v wrk >/dev/null 2>&1; then
    echo "installing wrk (apt-get)..." >&2
    apt-get install -y -qq wrk >/dev/null 2>&1 || { apt-get update -qq && apt-get install -y -qq wrk; }
fi

cargo build --release --quiet --bin shaftslam

SHAFTSLAM__LOG__LEVEL=warn SHAFTSLAM__POOL__QUEUE=4096 \
    "$root/target/release/shaftslam" serve --bind "$ADDR" >"$work/server.log" 2>&1 &
server=$!
trap 'kill "$server" 2>/dev/null || true; wait "$server" 2>/dev/null || true' EXIT
for _ in $(seq 100); do
    curl -fsS "http://$ADDR/healthz" >/dev/null 2>&1 && break
    sleep 0.1
done
curl -fsS "http://$ADDR/healthz" >/dev/null

datum='"r": 61.663, "k_bar": 4.812, "p": 0.5, "v_bar": 0.3187, "xi0": 0.5, "y_dot0": 3.41'
summary_body="{\"dimensionless\": {$datum}, \"history\": {\"points\": 0}}"
history_body="{\"dimensionless\": {$datum}, \"history\": {\"points\": 200}}"

fixed_script() { # name body
    cat >"$work/$1.lua" <<LUA
wrk.method = "POST"
wrk.headers["Content-Type"] = "application/json"
wrk.body = [[$2]]
LUA
}
fixed_script summary "$summary_body"
fixed_script history "$history_body"
cat >"$work/distinct.lua" <<'LUA'
wrk.method = "POST"
wrk.headers["Content-Type"] = "application/json"
local n = 0
function setup(thread)
  thread:set("seed", math.random(1, 1000000000))
end
function init(args)
  math.randomseed(seed or os.time())
end
request = function()
  n = n + 1
  local xi0 = 0.05 + 0.9 * math.random()
  local y = 1.0 + 4.0 * math.random()
  local body = string.format(
    '{"dimensionless": {"r": 61.663, "k_bar": 4.812, "p": 0.5, "v_bar": 0.3187, "xi0": %.15f, "y_dot0": %.15f}, "history": {"points": 0}}',
    xi0, y)
  return wrk.format(nil, nil, nil, body)
end
LUA

# Warm the cache for the cached scenarios, and check they answer 200.
for body in "$summary_body" "$history_body"; do
    curl -fsS -o /dev/null -H 'content-type: application/json' -d "$body" "http://$ADDR/v1/simulations"
done

results="$work/results.txt"
: >"$results"
run() { # label script
    echo "== $1" >&2
    out="$(wrk -t"$THREADS" -c"$CONNECTIONS" -d"$DURATION" --latency -s "$work/$2.lua" "http://$ADDR/v1/simulations")"
    echo "$out" >"$work/$2.wrk.txt"
    rps="$(awk '/^Requests\/sec:/ {print $2}' <<<"$out")"
    pct() { awk -v p="$1" '$1 == p {print $2}' <<<"$out"; }
    non2xx="$(awk '/Non-2xx or 3xx responses:/ {print $5}' <<<"$out")"
    printf '%-34s %12s %9s %9s %9s %9s %8s\n' "$1" "$rps" "$(pct 50%)" "$(pct 90%)" "$(pct 99%)" \
        "$(awk '/Latency/ && !/Distribution/ {print $4; exit}' <<<"$out")" "${non2xx:-0}" >>"$results"
}
run "cached, summary only" summary
run "cached, 200-point history" history
run "uncached, distinct cases" distinct

echo
echo "shaftslam load test: wrk -t$THREADS -c$CONNECTIONS -d$DURATION on $(nproc) cores, server and load generator on one machine"
printf '%-34s %12s %9s %9s %9s %9s %8s\n' "scenario" "req/s" "p50" "p90" "p99" "max" "non-2xx"
cat "$results"
echo
echo "server metrics after the run:"
metrics="$(curl -fsS "http://$ADDR/metrics")"
grep -E '^shaftslam_(simulations_total|cache_(hits|misses|coalesced)_total|blocking_pool_rejected_total|cache_entries)' <<<"$metrics" || true
awk '/^shaftslam_simulation_duration_seconds_sum/ {s=$2} /^shaftslam_simulation_duration_seconds_count/ {n=$2}
     END { if (n > 0) printf "mean simulation time (engine + JSON serialisation, on the pool): %.1f us over %d simulations\n", 1e6*s/n, n }' <<<"$metrics"
