"""A GLB written by `uvbrush param` imported by Blender's own glTF importer (headless): one UV layer
equal, corner by corner, to the UVs of the OBJ that `uvbrush param` writes, and unit normals.

    blender -b --factory-startup --python blender/tests/test_glb_import.py -- --uvbrush build/cli/uvbrush --out DIR
"""
import math
import os
import subprocess
import sys

import bpy
import numpy

# Debian's Blender 3.4 glTF importer still calls numpy.bool, which numpy 1.24 removed.
if not hasattr(numpy, "bool"):
    numpy.bool = bool


def main(argv):
    args = dict(zip(argv[::2], argv[1::2]))
    uvbrush, out = args["--uvbrush"], args["--out"]
    os.makedirs(out, exist_ok=True)
    mesh = os.path.join(out, "torus.obj")
    subprocess.run([uvbrush, "generate", "torus", "--n", "24", "-o", mesh], check=True)
    for ext in ("obj", "glb"):
        subprocess.run([uvbrush, "param", mesh, "-o", os.path.join(out, "map." + ext)], check=True, stdout=subprocess.DEVNULL)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_scene.gltf(filepath=os.path.join(out, "map.glb"))
    objects = [o for o in bpy.context.scene.objects if o.type == "MESH"]
    assert len(objects) == 1, objects
    m = objects[0].data
    vt, faces = [], []
    for line in open(os.path.join(out, "map.obj")):
        p = line.split()
        if p and p[0] == "vt":
            vt.append((float(p[1]), float(p[2])))
        elif p and p[0] == "f":
            faces.append([int(c.split("/")[1]) - 1 for c in p[1:]])
    assert len(m.uv_layers) == 1, len(m.uv_layers)
    assert len(m.polygons) == len(faces), (len(m.polygons), len(faces))
    uv = m.uv_layers[0].data
    worst = max(abs(a - b) for i, poly in enumerate(m.polygons) for k, li in enumerate(poly.loop_indices)
                for a, b in zip(uv[li].uv, vt[faces[i][k]]))
    assert worst < 1e-6, worst
    m.calc_normals_split()
    lengths = [math.sqrt(sum(c * c for c in loop.normal)) for loop in m.loops]
    assert m.has_custom_normals and min(lengths) > 0.999 and max(lengths) < 1.001
    print(f"glb import: {len(m.polygons)} faces, 1 UV layer, max UV difference {worst:.2e}, custom normals")


try:
    main(sys.argv[sys.argv.index("--") + 1:])
except Exception as e:  # a failure must make Blender exit non-zero
    import traceback
    traceback.print_exc()
    print(f"FAILED: {e}")
    sys.stdout.flush()
    os._exit(1)
os._exit(0)
