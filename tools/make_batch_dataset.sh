#!/usr/bin/env bash
# A dataset for `uvbrush batch`: generated shapes of several sizes and genera, links to the shared
# meshes (when ../shared/meshes is there), and broken files that must be refused, not stop the run.
#   bash tools/make_batch_dataset.sh OUT [UVBRUSH]   -> OUT/ with 200+ meshes, and OUT.jsonl (a manifest)
set -euo pipefail
out=${1:?usage: make_batch_dataset.sh OUT [path/to/uvbrush]}
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
uvbrush=${2:-$root/build/cli/uvbrush}
mkdir -p "$out/generated" "$out/broken" "$out/shared"
gen() { "$uvbrush" generate "$@" 2>/dev/null; }
for n in $(seq 2 2 40); do gen cube --n "$n" -o "$out/generated/cube_$n.obj"; done        # genus 0, 20 sizes
for n in $(seq 6 3 63); do gen torus --n "$n" -o "$out/generated/torus_$n.obj"; done      # genus 1
for n in $(seq 2 2 40); do gen sphere --n "$n" -o "$out/generated/sphere_$n.obj"; done    # genus 0, smooth
for n in $(seq 3 3 60); do gen grid --n "$n" -o "$out/generated/grid_$n.obj"; done        # open disks
for g in $(seq 1 8); do for n in $(seq 1 12); do                                  # genus 1..8
  gen holes --genus "$g" --n "$n" -o "$out/generated/holes_g${g}_n$n.obj"; done; done
shared=$root/../shared/meshes
if [ -d "$shared" ]; then
  for f in "$shared"/*.obj "$shared"/*.off; do ln -sf "$(cd "$(dirname "$f")" && pwd)/$(basename "$f")" "$out/shared/"; done
fi
# Broken: empty, truncated, NaN, out-of-range index, text, two components, non-manifold, binary junk.
: > "$out/broken/empty.obj"
printf 'OFF\n4 2 0\n0 0 0\n1 0 0\n' > "$out/broken/truncated.off"
printf 'v 0 0 0\nv 1 0 nan\nv 0 1 0\nf 1 2 3\n' > "$out/broken/nan.obj"
printf 'v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n' > "$out/broken/bad_index.obj"
echo "this is not a mesh" > "$out/broken/text.ply"
printf 'v 0 0 0\nv 1 0 0\nv 0 1 0\nv 5 0 0\nv 6 0 0\nv 5 1 0\nf 1 2 3\nf 4 5 6\n' > "$out/broken/two_parts.obj"
printf 'v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\nf 1 2 5\n' > "$out/broken/fin.obj"
head -c 4096 /dev/urandom > "$out/broken/junk.stl"
abs=$(cd "$out" && pwd)
find "$abs" -type f -o -type l | sort | sed 's/.*/{"mesh": "&"}/' > "$out.jsonl"
echo "dataset: $(wc -l < "$out.jsonl") meshes in $out (manifest $out.jsonl)"
