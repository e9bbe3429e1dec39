#!/usr/bin/env bash
# Regenerates the README's pictures of fandisk and of the painting controls with the built CLI:
#   bash tools/readme_pictures.sh [SHARED_MESHES_DIR]   (default ../shared/meshes)
# Every picture is `uvbrush render` (UV layout by region, checkerboard) of a map that
# `uvbrush param` or `uvbrush assist` wrote.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
meshes=${1:-$root/../shared/meshes}
U=${UVBRUSH:-$root/build/cli/uvbrush}
out=$root/docs/images
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
[ -f "$meshes/fandisk.obj" ] || { echo "readme_pictures: no fandisk.obj in $meshes" >&2; exit 2; }

# render MAP UV_PNG CHECKER_PNG REGION-FLAGS...
render() {
  local map=$1 uv=$2 checker=$3
  shift 3
  "$U" render "$map" -o "$work/r" --size 360 "$@" > /dev/null
  cp "$work/r_uv_regions.png" "$out/$uv"
  [ -n "$checker" ] && cp "$work/r_checker.png" "$out/$checker"
  return 0
}
fd=$meshes/fandisk.obj
crease=(--adjust-sharp 30)
ball=(--fixed-sphere 2.6,15,-0.9,1.5)

# The fandisk row at the top: initial, descent and spring with the creases as R_a.
"$U" param "$fd" -o "$work/init.obj" > /dev/null
"$U" assist "$fd" "${crease[@]}" -o "$work/descent.obj" > /dev/null
"$U" assist "$fd" "${crease[@]}" --solver spring -o "$work/spring.obj" > /dev/null
render "$work/init.obj" fandisk_uv_initial.png fandisk_checker_initial.png "${crease[@]}"
render "$work/descent.obj" fandisk_uv_descent.png fandisk_checker_descent.png "${crease[@]}"
render "$work/spring.obj" fandisk_uv_spring.png fandisk_checker_spring.png "${crease[@]}"

# Spring with R_f: creases R_a, a ball R_f that the spring keeps bit-identical.
"$U" assist "$fd" "${crease[@]}" "${ball[@]}" --solver spring -o "$work/spring_rf.obj" > /dev/null
render "$work/init.obj" controls_rf_initial.png "" "${crease[@]}" "${ball[@]}"
render "$work/spring_rf.obj" controls_rf_spring.png "" "${crease[@]}" "${ball[@]}"

# The descent: 20 vertex sweeps (the old default) against the default 8 Newton steps, knight labels.
kn=$meshes/decimated-knight.off
labels=(--labels "$meshes/decimated-knight-selection.dmat")
"$U" assist "$kn" "${labels[@]}" --global-steps 0 --sweeps 20 -o "$work/kn_sweeps.obj" > /dev/null
"$U" assist "$kn" "${labels[@]}" -o "$work/kn_newton.obj" > /dev/null
render "$work/kn_sweeps.obj" controls_descent_sweeps20.png "" "${labels[@]}"
render "$work/kn_newton.obj" controls_descent_newton.png "" "${labels[@]}"

# Target density: the creases at 2x and 4x the rest's texel density.
for r in 2 4; do
  "$U" assist "$fd" "${crease[@]}" --adjust-ratio $r -o "$work/ratio$r.obj" > /dev/null
  render "$work/ratio$r.obj" "controls_ratio$r.png" "" "${crease[@]}"
done

# Seam control: the assisted map on the default cut and on a cut kept off R_a.
"$U" assist "$fd" "${crease[@]}" --seams-avoid-adjust -o "$work/avoid.obj" > /dev/null
render "$work/descent.obj" controls_seams_default.png "" "${crease[@]}"
render "$work/avoid.obj" controls_seams_avoid.png "" "${crease[@]}"
echo "readme_pictures: pictures in $out"
