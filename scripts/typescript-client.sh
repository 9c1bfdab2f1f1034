#!/usr/bin/env bash
# TypeScript types generated from the committed OpenAPI document (openapi-typescript), used
# with openapi-fetch in strict mode by clients/typescript/probe.ts: `npm ci` (the versions of
# clients/typescript/package-lock.json, from the npm registry), generate the types,
# `tsc --strict --noEmit` (fails on a type error, or on a `@ts-expect-error` line that
# compiles), then the probe compiled and run against the release server on a loopback port
# chosen by the kernel (a case, its CSV and report, a study, a job polled to its report).
#   scripts/typescript-client.sh
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
client="$root/clients/typescript"
cd "$client"
# Node and npm: Debian's packages where the machine has none (the probe needs Node ≥ 18 for fetch).
if ! command -v npm >/dev/null 2>&1; then
    echo "== apt-get install nodejs npm (for the TypeScript client check)"
    apt-get update -q
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends nodejs npm
fi
npm ci --no-audit --no-fund --loglevel=error
rm -rf generated build
npx --no-install openapi-typescript "$root/openapi/openapi.json" -o generated/schema.d.ts
npx --no-install tsc --strict --noEmit -p .
echo "typescript-client: the generated types check in strict mode"
npx --no-install tsc --strict -p .

cd "$root"
cargo build --release --quiet --bin shaftslam
out="$root/target/typescript-client"
mkdir -p "$out"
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
[ -n "$addr" ] || { cat "$server_log"; echo "typescript-client: the server did not start" >&2; exit 1; }
node "$client/build/probe.js" "http://$addr"
