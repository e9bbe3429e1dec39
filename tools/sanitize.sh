#!/usr/bin/env bash
# The whole test suite under AddressSanitizer + UndefinedBehaviorSanitizer (build type Asan), the
# server tests included; the browser, Python, Blender and install tests run in the Release suite only
# (an ASan-built extension cannot be loaded into an uninstrumented interpreter).
#   bash tools/sanitize.sh        (after tools/setup.sh has installed the packages)
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${UVBRUSH_ASAN_BUILD_DIR:-$root/build-asan}
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Asan -DUVBRUSH_BUILD_BENCH=OFF -DUVBRUSH_BUILD_WEB=OFF -DUVBRUSH_PYTHON=OFF -DUVBRUSH_STRICT=ON > /dev/null
cmake --build "$build" -j "$(nproc)"
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1
export LSAN_OPTIONS="suppressions=$root/fuzz/lsan.supp:print_suppressions=0"
export UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1
cd "$build" && ctest --output-on-failure -j "$(nproc)"
