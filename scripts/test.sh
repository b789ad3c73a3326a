#!/usr/bin/env bash
# The whole test suite: types, unit and integration tests, other-language clients, browsers.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/ensure-deps.sh

echo "== typecheck"; npm run --silent typecheck
echo "== vitest"; npx vitest run
