#!/usr/bin/env bash
# Builds the browser front-end (frontend/) into assets/frontend/, which the binary compiles in
# (src/service/routes/frontend.rs): npm ci (the pinned package-lock.json), TypeScript types
# generated from the committed openapi/openapi.json, `tsc --strict` over the sources, then one
# esbuild bundle of the script (uPlot inside) and one of the stylesheet, the page, and uPlot's
# licence beside them.
#   scripts/frontend-build.sh           build, writing assets/frontend/ and frontend/src/api.d.ts
#   scripts/frontend-build.sh --check   build into a temporary directory and fail if the
#                                       committed files differ from that fresh build (CI)
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root/frontend"

check=
[ "${1:-}" = "--check" ] && check=1

echo "-- npm ci"
npm ci --no-audit --no-fund --loglevel=error

out="$root/assets/frontend"
types="src/api.d.ts"
if [ -n "$check" ]; then
    tmp=$(mktemp -d)
    trap 'rm -rf "$tmp"' EXIT
    out="$tmp/assets"
    types="$tmp/api.d.ts"
    mkdir -p "$out"
fi
mkdir -p "$out"

echo "-- openapi-typescript (types of openapi/openapi.json)"
npx --no-install openapi-typescript "$root/openapi/openapi.json" --output "$types" --silent
if [ -n "$check" ]; then
    # tsc checks the sources against the fresh types: put them where the sources import them.
    cmp -s "$types" src/api.d.ts || { echo "frontend/src/api.d.ts differs from the types of openapi/openapi.json: run scripts/frontend-build.sh and commit" >&2; exit 1; }
fi

echo "-- tsc --strict"
npx --no-install tsc --strict -p tsconfig.json

echo "-- esbuild"
npx --no-install esbuild src/main.ts --bundle --format=esm --target=es2022 --minify \
    --legal-comments=none --charset=utf8 --log-level=warning --outfile="$out/app.js"
npx --no-install esbuild src/style.css --bundle --minify --charset=utf8 --log-level=warning \
    --outfile="$out/app.css"
cp index.html "$out/index.html"
cp node_modules/uplot/LICENSE "$out/uplot-LICENSE.txt"

if [ -n "$check" ]; then
    if ! diff -r "$out" "$root/assets/frontend" >/dev/null; then
        diff -r "$out" "$root/assets/frontend" | head -20 >&2 || true
        echo "assets/frontend/ differs from a fresh build of frontend/: run scripts/frontend-build.sh and commit" >&2
        exit 1
    fi
    echo "assets/frontend/ and frontend/src/api.d.ts match a fresh build"
else
    ls -l "$out"
fi
