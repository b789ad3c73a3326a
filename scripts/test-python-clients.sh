#!/usr/bin/env bash
# Conformance tests of the hub's SignalR layer with the Python clients pysignalr and signalrcore.
# Starts a hub with the diagnostics hub on a free loopback port, runs pytest against it, and
# always stops the hub.
set -euo pipefail
cd "$(dirname "$0")/.."
tests=apps/hub/test/clients/python

if [ ! -x .venv/bin/python ]; then python3 -m venv .venv; fi
# Installs the pinned clients when they are missing (scripts/ensure-deps.sh does the same in CI).
if ! .venv/bin/python -c "import pysignalr, signalrcore, pytest, pytest_timeout" 2>/dev/null; then
  .venv/bin/pip install -q --disable-pip-version-check -r "$tests/requirements.txt"
fi

source scripts/lib/diag-hub.sh
start_diag_hub test-python-clients
url=$hub_url

echo "== python clients: pytest against $url"
status=0
CAM_HUB_URL="$url" timeout 300 .venv/bin/python -m pytest -q -p no:cacheprovider "$tests" || status=$?
if [ "$status" -ne 0 ]; then echo "== hub log"; tail -50 "$hub_log"; fi
exit "$status"
