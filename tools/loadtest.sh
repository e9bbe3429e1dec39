#!/usr/bin/env bash
# Starts `uvbrush serve` on a free loopback port, runs uvbrush-loadtest against it (default 32
# clients x 50 requests, hard stop 180 s), prints the figures, checks the server is still alive
# and stops it. Usage: bash tools/loadtest.sh [loadtest flags...]
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${UVBRUSH_BUILD_DIR:-$root/build}
log=$(mktemp)
"$build/cli/uvbrush" serve --port 0 --max-jobs 2 >"$log" 2>&1 &
pid=$!
trap 'kill $pid 2>/dev/null || true; rm -f "$log"' EXIT
for _ in $(seq 100); do grep -q "serving on" "$log" && break; sleep 0.1; done
port=$(sed -n 's#.*serving on http://127.0.0.1:\([0-9]*\)/.*#\1#p' "$log")
[ -n "$port" ] || { cat "$log"; echo "loadtest: server did not start" >&2; exit 1; }
rc=0
"$build/bench/uvbrush-loadtest" --port "$port" --clients 32 --requests 50 --deadline 180 "$@" || rc=$?
kill -0 $pid 2>/dev/null || { echo "loadtest: the server died" >&2; exit 1; }
echo "server peak RSS (VmHWM): $(grep VmHWM /proc/$pid/status | awk '{print $2/1024 " MB"}')"
exit $rc
