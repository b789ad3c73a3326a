#!/usr/bin/env bash
# The DDS bridge's tests: pytest in the repo venv, against a real hub the tests start themselves
# (node --import tsx apps/hub/src/main.ts on ephemeral ports) and DDS on loopback only.
set -euo pipefail
cd "$(dirname "$0")/.."

if [ ! -x .venv/bin/python ]; then
  python3 -m venv .venv
fi
# Install (editable) only when the package's declaration changed.
stamp=.venv/.cam-dds-bridge.sha
sum=$(cat bridges/dds/pyproject.toml packages/client-py/pyproject.toml | sha256sum | cut -d' ' -f1)
if [ "$(cat "$stamp" 2>/dev/null)" != "$sum" ] || ! .venv/bin/python -c 'import cam_dds_bridge, cam_sim, cyclonedds, pysignalr, jsonschema' 2>/dev/null; then
  .venv/bin/pip install -q --disable-pip-version-check -e packages/client-py  # the SDK the bridge depends on
  .venv/bin/pip install -q --disable-pip-version-check -e 'bridges/dds[test]'
  echo "$sum" > "$stamp"
fi

echo "== pytest bridges/dds"
# Each test bounds its own waits; the timeout here bounds the whole run.
timeout -k 10 600 .venv/bin/python -m pytest bridges/dds/tests -q -p no:cacheprovider "$@"
