#!/usr/bin/env bash
# `npm start`: the whole system on embedded defaults. Installs npm packages on a fresh clone,
# builds the web app, then runs the hub (which serves the app, /hub, /healthz, /metrics).
set -euo pipefail
cd "$(dirname "$0")/.."
[ -x node_modules/.bin/tsx ] || npm ci --no-audit --no-fund
npm run --silent build
exec node --import tsx apps/hub/src/main.ts
