#!/usr/bin/env bash
# Checks docs/protocol.md against a live hub: its examples are accepted, the refusal texts it quotes are
# the hub's own, and its Python, JavaScript and Java snippets run (connect, Hello, Subscribe, print states);
# and the JSON Schema files are valid draft 2020-12 with passing examples (Python jsonschema).
# Starts and stops its own hub on a free loopback port. Needs the repo venv (pysignalr) and Maven.
set -euo pipefail
cd "$(dirname "$0")/.."

if [ ! -x .venv/bin/python ]; then python3 -m venv .venv; fi
if ! .venv/bin/python -c "import pysignalr, jsonschema" 2>/dev/null; then
  .venv/bin/pip install -q --disable-pip-version-check pysignalr==1.3.3 jsonschema==4.26.0
fi
command -v mvn >/dev/null 2>&1 || { echo "test-protocol-docs: mvn is not installed (scripts/ensure-deps.sh installs it)" >&2; exit 1; }

echo "== protocol JSON Schema files with the reference validator (jsonschema)"
.venv/bin/python packages/protocol/test/live/check_schemas.py
echo "== protocol docs against a live hub"
timeout 900 node --import tsx packages/protocol/test/live/check-docs-live.ts
