#!/usr/bin/env bash
# Validates the committed OpenAPI document with openapi-spec-validator (from PyPI), installed
# into a virtualenv under target/ on first use. Exit status non-zero when invalid.
#   scripts/validate-openapi.sh [path/to/openapi.json]
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
spec="${1:-$root/openapi/openapi.json}"
venv="$root/target/openapi-venv"
if [ ! -x "$venv/bin/openapi-spec-validator" ]; then
    python3 -m venv "$venv"
    "$venv/bin/pip" install --quiet --disable-pip-version-check "openapi-spec-validator>=0.7,<1"
fi
"$venv/bin/openapi-spec-validator" "$spec"
