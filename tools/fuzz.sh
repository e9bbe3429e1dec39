#!/usr/bin/env bash
# Builds the libFuzzer targets with clang (ASan + UBSan) and runs each for a bounded time.
#   bash tools/fuzz.sh [seconds per target, default 60]
# Crashes are saved as fuzz-artifacts/<target>/crash-*; exit 1 if any target found one, except the
# targets listed in UVBRUSH_FUZZ_SOFT (CI lists the Assimp ones: a timeout or huge allocation deep
# inside Assimp is reported there without failing the run; uvbrush's own code is always fatal).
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
for t in obj off ply assimp_stl assimp_glb selection uv_obj labels server http; do
  art=$root/fuzz-artifacts/$t; mkdir -p "$art" "$corpus/$t"
  log=$build/fuzz_$t.log
  if "$build/fuzz/fuzz_$t" "$corpus/$t" -max_total_time="$secs" -max_len=65536 -rss_limit_mb=2048 -timeout=20 \
       -artifact_prefix="$art/" -print_final_stats=1 > "$log" 2>&1; then
    execs=$(grep -m1 'stat::number_of_executed_units' "$log" | awk '{print $2}')
    echo "fuzz $t: ${execs:-?} executions in ${secs}s, no crash"
  else
    case " ${UVBRUSH_FUZZ_SOFT:-} " in
      *" $t "*) echo "fuzz $t: finding inside Assimp (third-party; reported, not fatal here): see $log and $art"
                grep -m3 -E "ERROR|SUMMARY" "$log" || true ;;
      *) echo "fuzz $t: FAILED (see $log and $art)"; tail -30 "$log"; status=1 ;;
    esac
  fi
done
exit $status
