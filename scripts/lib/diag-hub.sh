# Sourced by the client test scripts: starts a hub with the diagnostics hub (/diag) on a free
# loopback port, waits (at most 30 s) for /healthz, sets $hub_url and $hub_log, and stops the hub
# when the sourcing script exits. No embedded worker: these suites test the SignalR layer only.
# Usage: start_diag_hub <name used in error messages>
start_diag_hub() {
  local name=$1 port
  port=$(node -e "const s=require('net').createServer().listen(0,'127.0.0.1',()=>{console.log(s.address().port);s.close()})")
  hub_log=$(mktemp)
  CAM_DIAG=1 CAM_WORKERS=0 HOST=127.0.0.1 PORT="$port" node --import tsx apps/hub/src/main.ts >"$hub_log" 2>&1 &
  hub_pid=$!
  trap 'kill "$hub_pid" 2>/dev/null || true; wait "$hub_pid" 2>/dev/null || true; rm -f "$hub_log"' EXIT
  hub_url="http://127.0.0.1:$port"
  for _ in $(seq 1 150); do
    if curl -fsS -o /dev/null --max-time 1 "$hub_url/healthz" 2>/dev/null; then return 0; fi
    if ! kill -0 "$hub_pid" 2>/dev/null; then echo "$name: the hub exited:" >&2; cat "$hub_log" >&2; exit 1; fi
    sleep 0.2
  done
  echo "$name: the hub did not answer /healthz within 30 s:" >&2; cat "$hub_log" >&2; exit 1
}
