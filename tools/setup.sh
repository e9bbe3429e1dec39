#!/usr/bin/env bash
# Set up uvbrush on a fresh Debian 12 machine (as root), build it, and run the demo or the tests.
#   bash tools/setup.sh demo   # install, build, run `uvbrush demo` (outputs in ./uvbrush-demo)
#   bash tools/setup.sh test   # install, build, run the whole test suite (ctest), browser tests included
#   bash tools/setup.sh serve  # install, build, start the web app on http://127.0.0.1:8080/
# Idempotent: re-running only rebuilds what changed.
set -euo pipefail
mode=${1:-test}
shift || true
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${UVBRUSH_BUILD_DIR:-$root/build}

packages=(build-essential cmake ninja-build pkg-config
  libeigen3-dev libsuitesparse-dev libopenblas-dev libcgal-dev libgmp-dev libmpfr-dev libboost-dev
  libassimp-dev nlohmann-json3-dev libcli11-dev libcpp-httplib-dev libtbb-dev libstb-dev
  libgtest-dev libgmock-dev libbenchmark-dev libpng-dev libopenexr-dev libtinygltf-dev
  pybind11-dev python3-dev python3-numpy)
# The web front end is built with Node.js + npm (the machine's own when present, else Debian's);
# the browser tests drive Debian's Chromium.
command -v node > /dev/null && command -v npm > /dev/null || packages+=(nodejs npm)
# The tests also run the Python module under pytest and the Blender add-on in Debian's Blender.
if [ "$mode" = test ]; then packages+=(chromium chromium-driver python3-pytest blender); fi
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO=sudo
  echo "setup: installing ${missing[*]}"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release ${UVBRUSH_CMAKE_ARGS:-}
cmake --build "$build" -j "$(nproc)"

case "$mode" in
  demo) "$build/cli/uvbrush" demo --out "${UVBRUSH_DEMO_OUT:-$root/uvbrush-demo}" ;;
  serve) exec "$build/cli/uvbrush" serve "$@" ;;
  test) cd "$build" && ctest --output-on-failure -j "$(nproc)" ;;
  *) echo "usage: tools/setup.sh demo|test|serve" >&2; exit 2 ;;
esac
