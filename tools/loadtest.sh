#!/usr/bin/env bash
# Starts `uvbrush serve` on a free loopback port with a 1 GB memory budget, runs uvbrush-loadtest
# against it (default 32 clients x 50 requests, hard stop 180 s, for at least 8 s, with 80 slowloris
# clients and 4 cross-origin clients alongside), prints the figures, checks the server is still alive and that
# its peak RSS stayed under the budget, and stops it. Usage: bash tools/loadtest.sh [loadtest flags...]
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${UVBRUSH_BUILD_DIR:-$root/build}
log=$(mktemp)
budget_mb=1024
"$build/cli/uvbrush" serve --port 0 --max-jobs 2 --threads 64 --head-timeout 3 --memory-budget-mb $budget_mb >"$log" 2>&1 &
pid=$!
trap 'kill $pid 2>/dev/null || true; rm -f "$log"' EXIT
for _ in $(seq 100); do grep -q "serving on" "$log" && break; sleep 0.1; done
port=$(sed -n 's#.*serving on http://127.0.0.1:\([0-9]*\)/.*#\1#p' "$log")
[ -n "$port" ] || { cat "$log"; echo "loadtest: server did not start" >&2; exit 1; }
rc=0
"$build/bench/uvbrush-loadtest" --port "$port" --clients 32 --requests 50 --deadline 180 \
  --min-seconds 8 --slow-clients 80 --cross-origin-clients 4 "$@" || rc=$?
kill -0 $pid 2>/dev/null || { echo "loadtest: the server died" >&2; exit 1; }
peak_kb=$(grep VmHWM /proc/$pid/status | awk '{print $2}')
echo "server peak RSS (VmHWM): $((peak_kb / 1024)) MB (memory budget $budget_mb MB)"
[ "$peak_kb" -lt $((budget_mb * 1024)) ] || { echo "loadtest: peak RSS over the memory budget" >&2; rc=1; }
exit $rc
