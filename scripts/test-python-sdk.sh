#!/usr/bin/env bash
# The Python SDK (packages/client-py): its generated models against the protocol's JSON Schema files (drift
# check), then pytest against real hubs the tests start themselves (node --import tsx apps/hub/src/main.ts on
# ephemeral loopback ports): the SDK's own tests and the detect-and-avoid example against a live crossing run.
set -euo pipefail
cd "$(dirname "$0")/.."

if [ ! -x .venv/bin/python ]; then python3 -m venv .venv; fi
if ! .venv/bin/python -c 'import cam_sim, pytest, pytest_timeout, pandas' 2>/dev/null; then
  .venv/bin/pip install -q --disable-pip-version-check -e 'packages/client-py[test,pandas,mcap]'
fi

echo "== python SDK: generated models up to date"
node --import tsx packages/protocol/scripts/python-models.ts --check
echo "== python SDK: pytest"
timeout -k 10 600 .venv/bin/python -m pytest -q -p no:cacheprovider packages/client-py/tests examples/python "$@"
