#!/usr/bin/env bash
# Conformance tests of the hub's SignalR layer with Microsoft's Java client (Maven, JUnit 5).
# Starts a hub with the diagnostics hub on a free loopback port, runs the tests against it, and
# always stops the hub. Dependencies are fetched on the first run (cached in ~/.m2 after that).
set -euo pipefail
cd "$(dirname "$0")/.."
project=apps/hub/test/clients/java

command -v mvn >/dev/null 2>&1 || { echo "test-java: mvn is not installed (scripts/ensure-deps.sh installs it)" >&2; exit 1; }

echo "== java: resolving Maven dependencies (first run downloads them)"
# Maven 3.8 prints bare ANSI resets even in batch mode; strip them so logs stay readable.
plain() { sed -u 's/\x1b\[[0-9;]*m//g'; }
(cd "$project" && mvn -q -B -Dstyle.color=never dependency:go-offline >/dev/null 2>&1) || (cd "$project" && mvn -B -Dstyle.color=never dependency:go-offline | plain)

source scripts/lib/diag-hub.sh
start_diag_hub test-java
url=$hub_url

echo "== java: mvn test against $url"
status=0
rm -rf "$project/target/surefire-reports"
(cd "$project" && CAM_HUB_URL="$url" timeout 300 mvn -q -B -Dstyle.color=never test) 2>&1 | plain || status=$?
# -q hides Surefire's own summary: print it from its reports, in its words.
if ls "$project"/target/surefire-reports/*.txt >/dev/null 2>&1; then
  grep -h '^Tests run:' "$project"/target/surefire-reports/*.txt | awk -F'[:,]' '
    { run += $2; fail += $4; err += $6; skip += $8 }
    END { printf "Tests run: %d, Failures: %d, Errors: %d, Skipped: %d\n", run, fail, err, skip }'
fi
if [ "$status" -ne 0 ]; then echo "== hub log"; tail -50 "$hub_log"; fi
exit "$status"
