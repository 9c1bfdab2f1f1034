#!/usr/bin/env bash
# Schema-driven fuzzing of the running API with schemathesis (PyPI, installed into a virtualenv
# under target/ on first use), from the committed OpenAPI document openapi/openapi.json.
#
# Builds and starts the release server on 127.0.0.1 on a free port chosen by the kernel, runs a
# bounded number of generated requests against every operation, stops the server, and exits
# non-zero if any check failed. Every request goes to that loopback server only.
#
#   scripts/schemathesis.sh                       # MAX_EXAMPLES=30 SEED=20261214 HARD_LIMIT_S=900
#   MAX_EXAMPLES=200 SEED=7 scripts/schemathesis.sh --continue-on-failure   # extra args: schemathesis run
#
# Checks (all of them fail the run):
#   not_a_server_error            no 5xx
#   status_code_conformance       every status code answered is documented for its operation
#   response_schema_conformance   every body matches the documented schema of its status
#   content_type_conformance      every Content-Type is a documented one
#   response_headers_conformance  documented response headers are present and well-formed
#   negative_data_rejection       schema-invalid requests are refused with a 4xx
#   unsupported_method            undocumented methods are refused (405 with Allow)
#   allow_header_conformance      405 answers carry a correct Allow header
#   missing_required_header, use_after_free, ensure_resource_availability, ignored_auth
# Left out: positive_data_acceptance (a schema-valid request must be accepted). JSON Schema
# cannot state every rule of a case (e.g. a physical case whose reduced parameters leave the
# model's domain, or work bounds of the running server), so a schema-valid case can rightly be
# answered 422; the 422 itself is documented and checked for its schema.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
MAX_EXAMPLES="${MAX_EXAMPLES:-30}"
SEED="${SEED:-20261214}"
HARD_LIMIT_S="${HARD_LIMIT_S:-900}"
venv="$root/target/st-venv"
report="$root/target/schemathesis"
if [ ! -x "$venv/bin/schemathesis" ]; then
    python3 -m venv "$venv"
    "$venv/bin/pip" install --quiet --disable-pip-version-check "schemathesis>=4.32,<5"
fi
cargo build --release --quiet --bin shaftslam

mkdir -p "$report"
log="$report/server.log"
# Port 0: the kernel picks a free port; the server logs the address it bound.
SHAFTSLAM__LOG__FORMAT=json SHAFTSLAM__LOG__LEVEL=info \
    "$root/target/release/shaftslam" serve --bind 127.0.0.1:0 >"$log" 2>&1 &
server=$!
trap 'kill "$server" 2>/dev/null || true; wait "$server" 2>/dev/null || true' EXIT
addr=""
for _ in $(seq 200); do
    addr="$(grep -o '"addr":"127\.0\.0\.1:[0-9]*"' "$log" | head -n 1 | cut -d'"' -f4 || true)"
    [ -n "$addr" ] && curl -fsS "http://$addr/healthz" >/dev/null 2>&1 && break
    kill -0 "$server" 2>/dev/null || { cat "$log"; echo "server did not start" >&2; exit 1; }
    sleep 0.1
done
[ -n "$addr" ] || { cat "$log"; echo "server did not report its address" >&2; exit 1; }
echo "== schemathesis against http://$addr (openapi/openapi.json, $MAX_EXAMPLES examples per operation, seed $SEED)"

# --max-response-time 30: the service's own bound on one request is server.request_timeout_ms
# (30 s, then a 503 problem), so an answer inside it is within contract. Every event's work is
# bounded by its step budget; the slowest seen (an impact velocity of 5e-324 rejecting every step
# to the budget, 13 s at N = 999) is now refused by the domain instead (1e-100 ≤ y_dot0).
status=0
timeout "$HARD_LIMIT_S" "$venv/bin/schemathesis" --no-color run openapi/openapi.json --url "http://$addr" \
    --max-examples "$MAX_EXAMPLES" --seed "$SEED" \
    --checks all --exclude-checks positive_data_acceptance \
    --workers 1 --request-timeout 60 --max-response-time 30 \
    --report junit,ndjson --report-dir "$report" \
    --suppress-health-check too_slow --generation-database none "$@" || status=$?

served="$(grep -c '"message":"finished processing request"' "$log" || true)"
echo "== requests the server answered: $served"
exit "$status"
