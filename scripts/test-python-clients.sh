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

port=$(node -e "const s=require('net').createServer().listen(0,'127.0.0.1',()=>{console.log(s.address().port);s.close()})")
log=$(mktemp)
CAM_DIAG=1 HOST=127.0.0.1 PORT="$port" node --import tsx apps/hub/src/main.ts >"$log" 2>&1 &
hub_pid=$!
cleanup() {
  kill "$hub_pid" 2>/dev/null || true
  wait "$hub_pid" 2>/dev/null || true
  rm -f "$log"
}
trap cleanup EXIT

url="http://127.0.0.1:$port"
for _ in $(seq 1 150); do # at most 30 s
  if curl -fsS -o /dev/null --max-time 1 "$url/healthz" 2>/dev/null; then break; fi
  if ! kill -0 "$hub_pid" 2>/dev/null; then echo "test-python-clients: the hub exited:" >&2; cat "$log" >&2; exit 1; fi
  sleep 0.2
done
curl -fsS -o /dev/null --max-time 1 "$url/healthz" || { echo "test-python-clients: the hub did not answer /healthz within 30 s:" >&2; cat "$log" >&2; exit 1; }

echo "== python clients: pytest against $url"
status=0
CAM_HUB_URL="$url" timeout 300 .venv/bin/python -m pytest -q -p no:cacheprovider "$tests" || status=$?
if [ "$status" -ne 0 ]; then echo "== hub log"; tail -50 "$log"; fi
exit "$status"
