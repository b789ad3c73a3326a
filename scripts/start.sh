#!/usr/bin/env bash
# `npm start`: the whole system on embedded defaults. Installs npm packages on a fresh clone,
# builds the web app, then runs the hub (which serves the app, /hub, /healthz, /metrics).
set -euo pipefail
cd "$(dirname "$0")/.."
[ -x node_modules/.bin/tsx ] || npm ci --no-audit --no-fund
npm run --silent build
# The whole system: one embedded worker (the hub's default) and the convoy and SAR services.
export CAM_SERVICES="${CAM_SERVICES:-1}"
# States live about 100 ms (the next one replaces them): a 64 MB young generation lets them die
# there instead of being copied and promoted, about a quarter less hub CPU per state (bench world-10k).
exec node --max-semi-space-size=64 --import tsx apps/hub/src/main.ts
