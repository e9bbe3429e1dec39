#!/usr/bin/env bash
# Compares `uvbrush hausdorff A B` with MeshLab's Hausdorff filter (meshlabserver under xvfb-run,
# Debian packages meshlab and xvfb). MeshLab's OBJ reader asserts on some files, so both meshes
# go through OFF first. Usage: tools/compare_meshlab.sh A.obj B.obj [face_samples]
set -euo pipefail
a=$1; b=$2; n=${3:-0}
uvbrush=${UVBRUSH:-$(dirname "$0")/../build/cli/uvbrush}
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
to_off() { python3 - "$1" "$2" <<'PY'
import sys
V=[];F=[]
for l in open(sys.argv[1]):
    s=l.split()
    if not s: continue
    if s[0]=='v': V.append(s[1:4])
    elif s[0]=='f':
        i=[int(c.split('/')[0]) for c in s[1:]]; i=[k-1 if k>0 else len(V)+k for k in i]
        F+= [(i[0],i[k],i[k+1]) for k in range(1,len(i)-1)]
with open(sys.argv[2],'w') as o:
    o.write(f"OFF\n{len(V)} {len(F)} 0\n"); o.writelines(' '.join(v)+'\n' for v in V); o.writelines(f"3 {x} {y} {z}\n" for x,y,z in F)
PY
}
case "$a" in *.off) cp "$a" "$tmp/a.off";; *) to_off "$a" "$tmp/a.off";; esac
case "$b" in *.off) cp "$b" "$tmp/b.off";; *) to_off "$b" "$tmp/b.off";; esac
fa=$(sed -n 2p "$tmp/a.off" | cut -d' ' -f2); fb=$(sed -n 2p "$tmp/b.off" | cut -d' ' -f2)
[ "$n" -gt 0 ] || n=$(( 10 * (fa > fb ? fa : fb) ))
diag=$("$uvbrush" info "$tmp/a.off" --json | python3 -c 'import json,sys; print(json.load(sys.stdin)["bbox_diagonal"])')
filter() { cat <<XML
 <filter name="Hausdorff Distance">
  <Param type="RichMesh" value="$1" name="SampledMesh"/><Param type="RichMesh" value="$2" name="TargetMesh"/>
  <Param type="RichBool" value="false" name="SaveSample"/><Param type="RichBool" value="$3" name="SampleVert"/>
  <Param type="RichBool" value="$3" name="SampleEdge"/><Param type="RichBool" value="false" name="SampleFauxEdge"/>
  <Param type="RichBool" value="true" name="SampleFace"/><Param type="RichInt" value="$n" name="SampleNum"/>
  <Param type="RichAbsPerc" value="$diag" min="0" max="$diag" name="MaxDist"/>
 </filter>
XML
}
for mode in all faces; do
  v=true; [ $mode = faces ] && v=false
  { echo '<!DOCTYPE FilterScript><FilterScript>'; filter 0 1 $v; filter 1 0 $v; echo '</FilterScript>'; } > "$tmp/$mode.mlx"
  xvfb-run -a meshlabserver -i "$tmp/a.off" -i "$tmp/b.off" -s "$tmp/$mode.mlx" -l "$tmp/$mode.log" > /dev/null 2>&1
  echo "MeshLab, samples on vertices+edges+faces=$v+$v+true:"
  grep -A1 "Sampled" "$tmp/$mode.log" | grep -E "Sampled|max" | sed 's/^ */  /'
done
echo "uvbrush (max over vertices, edges and faces; mean and RMS over the face samples):"
"$uvbrush" hausdorff "$tmp/a.off" "$tmp/b.off" --samples "$n" --refine-faces 0 | sed 's/^/  /'
