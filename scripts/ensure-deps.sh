#!/usr/bin/env bash
# Installs, idempotently, what the test suite needs beyond npm packages: Debian's Chromium,
# Redis, Maven for the Java client test, and a Python venv for the Python clients and the DDS bridge.
set -euo pipefail
cd "$(dirname "$0")/.."

need_apt=()
command -v chromium >/dev/null 2>&1 || need_apt+=(chromium)
command -v redis-server >/dev/null 2>&1 || need_apt+=(redis-server)
command -v mvn >/dev/null 2>&1 || need_apt+=(maven)
if [ ${#need_apt[@]} -gt 0 ]; then
  if [ "$(id -u)" = 0 ]; then SUDO=""; else SUDO="sudo"; fi
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${need_apt[@]}" >/dev/null
fi

if [ ! -x .venv/bin/python ]; then
  python3 -m venv .venv
fi
if [ -f requirements-test.txt ]; then
  stamp=.venv/.requirements-test.sha
  sum=$(sha256sum requirements-test.txt $(ls bridges/dds/pyproject.toml 2>/dev/null) | sha256sum | cut -d' ' -f1)
  if [ "$(cat "$stamp" 2>/dev/null)" != "$sum" ]; then
    .venv/bin/pip install -q --disable-pip-version-check -r requirements-test.txt
    echo "$sum" > "$stamp"
  fi
fi
