#!/usr/bin/env bash
# Benchmark of a sustained-slamming Monte Carlo as a job (a measurement, not a test): starts
# the release server on a free loopback port in a scratch directory under target/, posts
# `{"run": cases/datum-skip.json, "seeds": SEEDS, "rms_m": RMS_M, "async": true}` ROUNDS
# times (each round a new RMS, so none is a cache hit), and prints the wall time from the
# 202 to state "succeeded" (polled every 50 ms), the fraction of growing runs and the
# median largest bunton force. Stops the server at the end. Needs python3.
#   scripts/monte-carlo-bench.sh                         # 1000 seeds, 3 rounds, 2 job threads
#   JOB_THREADS=1 scripts/monte-carlo-bench.sh           # the default of a 2-core machine
#   SEEDS=200 ROUNDS=5 scripts/monte-carlo-bench.sh
#   SHAFTSLAM_BIN=path/to/shaftslam scripts/monte-carlo-bench.sh   # another binary (no build)
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
SEEDS="${SEEDS:-1000}"
ROUNDS="${ROUNDS:-3}"
JOB_THREADS="${JOB_THREADS:-2}"
if [ -z "${SHAFTSLAM_BIN:-}" ]; then
    cargo build --release --quiet
    SHAFTSLAM_BIN="$root/target/release/shaftslam"
fi
work="$root/target/monte-carlo-bench"
rm -rf "$work" && mkdir -p "$work"
cd "$work"
SHAFTSLAM__SERVER__BIND=127.0.0.1:0 SHAFTSLAM__JOBS__THREADS="$JOB_THREADS" \
    "$SHAFTSLAM_BIN" serve >server.log 2>&1 &
server=$!
trap 'kill "$server" 2>/dev/null || true; wait "$server" 2>/dev/null || true' EXIT
python3 - "$root/cases/datum-skip.json" "$SEEDS" "$ROUNDS" "$JOB_THREADS" <<'EOF'
import json, re, sys, time, urllib.request

case_path, seeds, rounds, threads = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
address = None
for _ in range(100):
    found = re.search(r"127\.0\.0\.1:(\d+)", open("server.log").read())
    if found:
        address = found.group(0)
        break
    time.sleep(0.1)
if address is None:
    sys.exit("the server did not say where it listens: see target/monte-carlo-bench/server.log")

def call(method, path, body=None):
    request = urllib.request.Request(
        f"http://{address}{path}", method=method,
        data=json.dumps(body).encode() if body is not None else None,
        headers={"content-type": "application/json"})
    with urllib.request.urlopen(request) as answer:
        return answer.status, {k.lower(): v for k, v in answer.headers.items()}, answer.read()

run = json.load(open(case_path))
run["history"] = {"points": 0}
walls = []
for round in range(rounds):
    study = {"run": run, "seeds": seeds, "rms_m": 0.002 + 1e-5 * round, "async": True}
    start = time.monotonic()
    status, headers, _ = call("POST", "/v1/studies/sustained-monte-carlo", study)
    if status != 202:
        sys.exit(f"expected 202, got {status}")
    while True:
        _, _, body = call("GET", headers["location"])
        job = json.loads(body)
        if job["state"] in ("succeeded", "failed", "cancelled"):
            break
        time.sleep(0.05)
    wall = time.monotonic() - start
    if job["state"] != "succeeded":
        sys.exit(f"job {job['state']}: {job}")
    _, _, body = call("GET", job["result_url"])
    result = json.loads(body)
    median = result["quantiles"]["value_n"][result["quantiles"]["probability"].index(0.5)]
    walls.append(wall)
    print(f"round {round + 1}: {seeds} seeds, {threads} job thread(s): {wall:.2f} s "
          f"({1000 * wall / seeds:.1f} ms per seed), fraction growing {result['fraction_growing']:.3f}, "
          f"median largest bunton force {median / 1e3:.0f} kN")
walls.sort()
print(f"median of {rounds}: {walls[len(walls) // 2]:.2f} s")
EOF
