#!/usr/bin/env bash
# `npm test`: the whole test suite: types, unit and integration tests, other-language clients, browsers.
set -euo pipefail
cd "$(dirname "$0")/.."
[ -x node_modules/.bin/tsx ] || npm ci --no-audit --no-fund
bash scripts/ensure-deps.sh

echo "== typecheck"; npm run --silent typecheck
echo "== dependencies"; node scripts/check-deps.mjs --self-test
echo "== vitest"; npx vitest run
echo "== java client"; bash scripts/test-java.sh
echo "== python clients"; bash scripts/test-python-clients.sh
echo "== python SDK"; bash scripts/test-python-sdk.sh
echo "== DDS bridge"; bash scripts/test-dds.sh
echo "== protocol docs"; bash scripts/test-protocol-docs.sh
echo "== browsers"; bash scripts/test-e2e.sh
