#!/usr/bin/env bash
# Property-based check of the running API against its own OpenAPI document with schemathesis
# (PyPI, installed into a virtualenv under target/ on first use). Starts the release server on
# loopback, runs a bounded number of generated requests per operation, stops the server.
#   scripts/schemathesis.sh            # MAX_EXAMPLES=60 PORT=18093
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
MAX_EXAMPLES="${MAX_EXAMPLES:-60}"
PORT="${PORT:-18093}"
ADDR="127.0.0.1:$PORT"
venv="$root/target/st-venv"
if [ ! -x "$venv/bin/schemathesis" ]; then
    python3 -m venv "$venv"
    "$venv/bin/pip" install --quiet --disable-pip-version-check "schemathesis>=4,<5"
fi
cargo build --release --quiet --bin shaftslam
SHAFTSLAM__LOG__LEVEL=warn "$root/target/release/shaftslam" serve --bind "$ADDR" >/dev/null 2>&1 &
server=$!
trap 'kill "$server" 2>/dev/null || true; wait "$server" 2>/dev/null || true' EXIT
for _ in $(seq 100); do
    curl -fsS "http://$ADDR/healthz" >/dev/null 2>&1 && break
    sleep 0.1
done
# positive_data_acceptance is left out: the schema cannot say "exactly one of dimensionless or
# physical" or every cross-field rule, so schema-valid cases can still be invalid (422).
"$venv/bin/schemathesis" run "http://$ADDR/openapi.json" --url "http://$ADDR" \
    --max-examples "$MAX_EXAMPLES" --checks all --exclude-checks positive_data_acceptance -n 1
