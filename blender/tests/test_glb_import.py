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
    round_trip(uvbrush, out)


def loop_normals(obj):
    """Per-loop (position, normal) of an object in world space."""
    m = obj.data
    m.calc_normals_split()
    M = obj.matrix_world
    R = M.to_3x3().inverted().transposed()
    out = []
    for loop in m.loops:
        p = M @ m.vertices[loop.vertex_index].co
        n = (R @ loop.normal).normalized()
        out.append((p.copy(), n))
    return out


def round_trip(uvbrush, out):
    """Blender -> uvbrush -> Blender: two objects (a smooth Suzanne, a flat torus, a material each),
    exported as OBJ and as GLB, mapped by `uvbrush param`, imported again: two objects, one UV layer
    each, every object's UVs in its own region of [0, 1]^2, the materials and the input normals."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.mesh.primitive_monkey_add(location=(0, 0, 0))
    suz = bpy.context.active_object
    suz.name = "Suz"
    bpy.ops.object.shade_smooth()
    bpy.ops.mesh.primitive_torus_add(location=(4, 0, 0))
    ring = bpy.context.active_object
    ring.name = "Ring"
    for o, name in ((suz, "MatA"), (ring, "MatB")):
        o.data.materials.append(bpy.data.materials.new(name))
    from mathutils.kdtree import KDTree
    before = {o.name: loop_normals(o) for o in (suz, ring)}
    trees = {}
    for name, loops in before.items():
        tree = KDTree(len(loops))
        for i, (p, _) in enumerate(loops):
            tree.insert(p, i)
        tree.balance()
        trees[name] = tree
    bpy.ops.object.select_all(action="SELECT")
    src = {"obj": os.path.join(out, "two.obj"), "glb": os.path.join(out, "two.glb")}
    bpy.ops.wm.obj_export(filepath=src["obj"], export_uv=False, export_materials=True)
    bpy.ops.export_scene.gltf(filepath=src["glb"], export_format="GLB", export_texcoords=False, export_materials="EXPORT")
    for ext, path in src.items():
        mapped = os.path.join(out, "two_map." + ext)
        subprocess.run([uvbrush, "param", path, "-o", mapped, "--quiet"], check=True)
        bpy.ops.wm.read_factory_settings(use_empty=True)
        if ext == "glb":
            bpy.ops.import_scene.gltf(filepath=mapped)
        else:
            bpy.ops.wm.obj_import(filepath=mapped)
        objects = sorted((o for o in bpy.context.scene.objects if o.type == "MESH"), key=lambda o: o.name)
        assert [o.name for o in objects] == ["Ring", "Suz"], (ext, [o.name for o in objects])
        boxes = {}
        for o in objects:
            m = o.data
            assert len(m.uv_layers) == 1, (ext, o.name, len(m.uv_layers))
            uv = [tuple(d.uv) for d in m.uv_layers[0].data]
            lo = [min(c[i] for c in uv) for i in range(2)]
            hi = [max(c[i] for c in uv) for i in range(2)]
            assert min(lo) >= 0 and max(hi) <= 1, (ext, o.name, lo, hi)
            boxes[o.name] = (lo, hi)
            assert [mat.name for mat in m.materials] == [("MatA" if o.name == "Suz" else "MatB")], (ext, o.name, list(m.materials))
            worst, new = 0.0, 0
            for p, n in loop_normals(o):
                cands = [before[o.name][i][1] for _, i, _ in trees[o.name].find_range(p, 1e-4)]
                if not cands:  # a vertex that chord insertion added: its normal is its face's
                    new += 1
                    continue
                worst = max(worst, min((n - c).length for c in cands))
            assert new <= 24, (ext, o.name, new, "loops at positions the input does not have")
            assert worst < 2e-3, (ext, o.name, "normals differ from the input's by", worst)
        (alo, ahi), (blo, bhi) = boxes["Ring"], boxes["Suz"]
        apart = ahi[0] <= blo[0] or bhi[0] <= alo[0] or ahi[1] <= blo[1] or bhi[1] <= alo[1]
        assert apart, (ext, boxes)
        print(f"round trip {ext}: Ring {boxes['Ring']}, Suz {boxes['Suz']}: own regions, materials and normals kept")


try:
    main(sys.argv[sys.argv.index("--") + 1:])
except Exception as e:  # a failure must make Blender exit non-zero
    import traceback
    traceback.print_exc()
    print(f"FAILED: {e}")
    sys.stdout.flush()
    os._exit(1)
os._exit(0)
