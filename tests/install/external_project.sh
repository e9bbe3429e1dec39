#!/usr/bin/env bash
# Installs the build tree into a fresh prefix and uses it as an outside user would:
# the CMake package (examples/external), the pkg-config file, the installed CLI and Python module.
#   tests/install/external_project.sh BUILD_DIR SOURCE_DIR PYTHON
set -euo pipefail
build=$1 src=$2 python=${3:-/usr/bin/python3}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
prefix=$work/prefix

cmake --install "$build" --prefix "$prefix" > "$work/install.log"
for f in include/uvbrush/pipeline/project.h include/uvbrush/io/mesh_io.h libuvbrush_core.a libuvbrush_io.a \
         uvbrushConfig.cmake uvbrushConfigVersion.cmake uvbrush.pc bin/uvbrush; do
  [ -n "$(find "$prefix" -path "*$f" -print -quit)" ] || { echo "FAIL: $f was not installed"; exit 1; }
done
pcdir=$(dirname "$(find "$prefix" -name uvbrush.pc -print -quit)")
"$prefix/bin/uvbrush" generate cube --n 12 -o "$work/cube.obj" 2> /dev/null

echo "== CMake: find_package(uvbrush) in examples/external"
cmake -S "$src/examples/external" -B "$work/ext" -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH="$prefix" > "$work/configure.log"
cmake --build "$work/ext" > "$work/build.log" || { cat "$work/build.log"; exit 1; }
out=$("$work/ext/assist_ball" "$work/cube.obj" "$work/ball.obj")
echo "$out"
grep -q "flipped 0" <<< "$out" || { echo "FAIL: the external program's map has flips"; exit 1; }
grep -q "^vt " "$work/ball.obj" || { echo "FAIL: no UVs written"; exit 1; }

echo "== pkg-config: one compiler command"
export PKG_CONFIG_PATH=$pcdir
c++ -O1 "$src/examples/external/main.cpp" $(pkg-config --cflags --libs uvbrush) -o "$work/assist_ball_pc"
"$work/assist_ball_pc" "$work/cube.obj" "$work/ball_pc.obj"
cmp -s "$work/ball.obj" "$work/ball_pc.obj" || { echo "FAIL: the two builds disagree"; exit 1; }

echo "== Python: the installed module"
site=$(find "$prefix" -name 'uvbrush*.so' -path '*-packages*' -printf '%h\n' | head -1)
if [ -z "$site" ]; then
  if [ ! -e "$build/python/CMakeFiles" ] && [ "${CI:-}" != true ]; then echo "the Python module was not built: skipped"; echo OK; exit 0; fi
  echo "FAIL: the Python module was not installed into a site-packages / dist-packages"; exit 1
fi
PYTHONPATH=$site "$python" -c "import uvbrush, sys; V, F = uvbrush.load(sys.argv[1]); r = uvbrush.parameterize(V, F); \
assert r.metrics['flipped'] == 0; print(uvbrush.__file__, r)" "$work/cube.obj"
echo "OK"
