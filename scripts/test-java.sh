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
  if ! kill -0 "$hub_pid" 2>/dev/null; then echo "test-java: the hub exited:" >&2; cat "$log" >&2; exit 1; fi
  sleep 0.2
done
curl -fsS -o /dev/null --max-time 1 "$url/healthz" || { echo "test-java: the hub did not answer /healthz within 30 s:" >&2; cat "$log" >&2; exit 1; }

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
if [ "$status" -ne 0 ]; then echo "== hub log"; tail -50 "$log"; fi
exit "$status"
