#!/usr/bin/env bash
# Installs, idempotently, what the test suite needs beyond npm packages: Debian's Chromium for the
# browser tests, Maven for the Java client test, redis-server and haproxy for the scale-out tests
# (each test starts its own on a free port; none is started as a system service here), and a
# Python venv for the Python clients and the DDS bridge.
set -euo pipefail
cd "$(dirname "$0")/.."

need_apt=()
command -v chromium >/dev/null 2>&1 || need_apt+=(chromium)
command -v mvn >/dev/null 2>&1 || need_apt+=(maven)
command -v redis-server >/dev/null 2>&1 || need_apt+=(redis-server)
command -v haproxy >/dev/null 2>&1 || [ -x /usr/sbin/haproxy ] || need_apt+=(haproxy)
if [ ${#need_apt[@]} -gt 0 ]; then
  if [ "$(id -u)" = 0 ]; then SUDO=""; else SUDO="sudo"; fi
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${need_apt[@]}" >/dev/null
fi

if [ ! -x .venv/bin/python ]; then
  python3 -m venv .venv
fi
# Python packages: the Python SignalR client tests, the Python SDK (with pandas), the DDS bridge (editable, with its test extras) and the
# MCAP recording check (mcap, jsonschema).
# A stamp of the requirement files' hashes keeps reruns instant.
py_inputs=$(ls apps/hub/test/clients/python/requirements.txt packages/client-py/pyproject.toml bridges/dds/pyproject.toml packages/services/test/python/requirements.txt 2>/dev/null || true)
if [ -n "$py_inputs" ]; then
  stamp=.venv/.deps.sha
  sum=$(cat $py_inputs | sha256sum | cut -d' ' -f1)
  if [ "$(cat "$stamp" 2>/dev/null)" != "$sum" ]; then
    pip=(.venv/bin/pip install -q --disable-pip-version-check)
    if [ -f apps/hub/test/clients/python/requirements.txt ]; then
      "${pip[@]}" -r apps/hub/test/clients/python/requirements.txt
    fi
    if [ -f packages/services/test/python/requirements.txt ]; then
      "${pip[@]}" -r packages/services/test/python/requirements.txt
    fi
    if [ -f packages/client-py/pyproject.toml ]; then  # the Python SDK (before the DDS bridge, which needs it)
      "${pip[@]}" -e "packages/client-py[test,pandas,mcap]"
    fi
    if [ -f bridges/dds/pyproject.toml ]; then
      "${pip[@]}" -e "bridges/dds[test]"
    fi
    echo "$sum" > "$stamp"
  fi
fi
