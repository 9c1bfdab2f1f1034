#!/usr/bin/env bash
# Generates a Python client from the committed OpenAPI document with an off-the-shelf
# generator (openapi-python-client, from PyPI, into a virtualenv under target/ on first use)
# and uses it against the release server on a loopback port chosen by the kernel: a POST of a
# case through the generated models, and a GET of the result by its id
# (scripts/client-smoke/smoke.py). Fails if the generator drops a schema or the client fails.
#   scripts/generated-client.sh
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
venv="$root/target/client-venv"
out="$root/target/generated-client"
if [ ! -x "$venv/bin/openapi-python-client" ]; then
    python3 -m venv "$venv"
    "$venv/bin/pip" install --quiet --disable-pip-version-check "openapi-python-client==0.29.1"
fi
rm -rf "$out" && mkdir -p "$out"
log="$out/generate.log"
"$venv/bin/openapi-python-client" generate --path openapi/openapi.json --meta none \
    --output-path "$out/shaftslam_client" >"$log" 2>&1 || { cat "$log"; exit 1; }
# The generator warns and drops what it cannot read; only the /metrics text format may be
# skipped (it has no model to generate).
if grep -q "Unable to process schema" "$log"; then
    cat "$log"
    echo "generated-client: the generator dropped schemas" >&2
    exit 1
fi

cargo build --release --quiet --bin shaftslam
server_log="$out/server.log"
SHAFTSLAM__LOG__FORMAT=json SHAFTSLAM__LOG__LEVEL=info \
    "$root/target/release/shaftslam" serve --bind 127.0.0.1:0 >"$server_log" 2>&1 &
server=$!
trap 'kill "$server" 2>/dev/null || true; wait "$server" 2>/dev/null || true' EXIT
addr=""
for _ in $(seq 200); do
    addr="$(grep -o '"addr":"127\.0\.0\.1:[0-9]*"' "$server_log" | head -n 1 | cut -d'"' -f4 || true)"
    [ -n "$addr" ] && curl -fsS "http://$addr/healthz" >/dev/null 2>&1 && break
    sleep 0.1
done
[ -n "$addr" ] || { cat "$server_log"; echo "generated-client: the server did not start" >&2; exit 1; }
PYTHONPATH="$out" "$venv/bin/python" scripts/client-smoke/smoke.py "http://$addr"
