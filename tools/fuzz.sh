#!/usr/bin/env bash
# Builds the libFuzzer targets with clang (ASan + UBSan) and runs each for a bounded time.
#   bash tools/fuzz.sh [seconds per target, default 60]
# Crashes are saved as fuzz-artifacts/<target>/crash-*; exit 1 if any target found one.
set -euo pipefail
secs=${1:-60}
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${UVBRUSH_FUZZ_BUILD_DIR:-$root/build-fuzz}
if ! command -v clang++ > /dev/null || ! dpkg-query -W -f='${Status}' libclang-rt-14-dev 2>/dev/null | grep -q "install ok installed"; then
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO=sudo
  $SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends clang libclang-rt-14-dev
fi
cmake -S "$root" -B "$build" -G Ninja -DUVBRUSH_FUZZ=ON -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_COMPILER=clang++ > /dev/null
cmake --build "$build" -j "$(nproc)"
corpus=$build/corpus
"$build/fuzz/make_fuzz_corpus" "$corpus" > /dev/null
status=0
export LSAN_OPTIONS="suppressions=$root/fuzz/lsan.supp:print_suppressions=0"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
for t in obj off assimp_ply assimp_stl assimp_glb selection uv_obj labels; do
  art=$root/fuzz-artifacts/$t; mkdir -p "$art" "$corpus/$t"
  log=$build/fuzz_$t.log
  if "$build/fuzz/fuzz_$t" "$corpus/$t" -max_total_time="$secs" -max_len=65536 -rss_limit_mb=2048 -timeout=20 \
       -artifact_prefix="$art/" -print_final_stats=1 > "$log" 2>&1; then
    execs=$(grep -m1 'stat::number_of_executed_units' "$log" | awk '{print $2}')
    echo "fuzz $t: ${execs:-?} executions in ${secs}s, no crash"
  else
    echo "fuzz $t: FAILED (see $log and $art)"; tail -30 "$log"; status=1
  fi
done
exit $status
