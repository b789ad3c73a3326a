#!/usr/bin/env bash
# Browser tests: builds the web app, starts a hub on a free port and drives Chromium tabs against it.
set -euo pipefail
cd "$(dirname "$0")/.."
exec npx playwright test --config e2e/playwright.config.ts "$@"
