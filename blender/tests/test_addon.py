"""The add-on in Debian's Blender, headless:
    blender -b --factory-startup --python blender/tests/test_addon.py -- --addons DIR [--meshes DIR] [--out DIR]

Builds meshes in Blender (a subdivided quad cube, a cylinder with 16-gon caps, fandisk imported from
the shared meshes), paints R_a / R_f as vertex groups, runs bpy.ops.uvbrush.unwrap() and checks the
`uvbrush` layer: active, in [0,1]^2, flip-free, R_a texel density x2 or more, every R_f UV
bit-identical to the initial map, polygons whole, the object's other UV layers untouched; errors
come back as reports, never tracebacks. Renders fandisk with a checker through the layer.
Exit 0 = passed, 1 = failed, 77 = skipped (the shared meshes absent, unless CI=true)."""
import argparse
import os
import sys
import traceback

import bpy
import bmesh
import numpy as np

argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
ap = argparse.ArgumentParser()
ap.add_argument("--addons", required=True)
ap.add_argument("--meshes", default="")
ap.add_argument("--out", default="")
args = ap.parse_args(argv)
sys.path.insert(0, args.addons)

failures = []


def check(cond, what):
    print(("  ok   " if cond else "  FAIL ") + what, flush=True)
    if not cond:
        failures.append(what)


def clear_scene():
    for o in list(bpy.data.objects):
        bpy.data.objects.remove(o, do_unlink=True)


def select_only(obj):
    for o in bpy.context.view_layer.objects:
        o.select_set(False)
    obj.select_set(True)
    bpy.context.view_layer.objects.active = obj


def layer_uv(obj, name="uvbrush"):
    layer = obj.data.uv_layers[name]
    uv = np.empty(2 * len(obj.data.loops), np.float32)
    layer.data.foreach_get("uv", uv)
    return uv.reshape(-1, 2)


def triangles(obj):
    me = obj.data
    me.calc_loop_triangles()
    loops = np.empty(3 * len(me.loop_triangles), np.int32)
    me.loop_triangles.foreach_get("loops", loops)
    verts = np.empty(3 * len(me.loop_triangles), np.int32)
    me.loop_triangles.foreach_get("vertices", verts)
    return loops.reshape(-1, 3), verts.reshape(-1, 3)


def uv_areas(uv, L):
    a, b, c = uv[L[:, 0]].astype(float), uv[L[:, 1]].astype(float), uv[L[:, 2]].astype(float)
    return 0.5 * ((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))


def areas_3d(obj, Tv):
    co = np.empty(3 * len(obj.data.vertices))
    obj.data.vertices.foreach_get("co", co)
    P = co.reshape(-1, 3)
    return 0.5 * np.linalg.norm(np.cross(P[Tv[:, 1]] - P[Tv[:, 0]], P[Tv[:, 2]] - P[Tv[:, 0]]), axis=1)


def density(uv, obj, region):
    """Texel density of a triangle set relative to the whole map: its UV area share over its 3D area share."""
    L, Tv = triangles(obj)
    ua, a3 = uv_areas(uv, L), areas_3d(obj, Tv)
    return (ua[region].sum() / ua.sum()) / (a3[region].sum() / a3.sum())


def paint(obj, name, vertices):
    g = obj.vertex_groups.get(name) or obj.vertex_groups.new(name=name)
    g.add([int(v) for v in vertices], 1.0, "REPLACE")


def check_map(obj, initial_uv, adjust_tris, fixed_loops, label):
    uv = layer_uv(obj)
    me = obj.data
    check(me.uv_layers.active.name == "uvbrush", f"{label}: the uvbrush layer is active")
    check(uv.min() >= 0 and uv.max() <= 1, f"{label}: UVs in [0,1]^2 (min {uv.min():.4g}, max {uv.max():.4g})")
    L, _ = triangles(obj)
    a = uv_areas(uv, L)
    check((a > 0).all(), f"{label}: flip-free ({int((a <= 0).sum())} of {len(a)} triangles not positive)")
    d0, d1 = density(initial_uv, obj, adjust_tris), density(uv, obj, adjust_tris)
    check(d1 >= 2 * d0, f"{label}: R_a density {d0:.3f} -> {d1:.3f} (x{d1 / d0:.2f}, need >= 2)")
    same = np.array_equal(uv[fixed_loops].view(np.uint32), initial_uv[fixed_loops].view(np.uint32))
    moved = np.abs(uv[fixed_loops] - initial_uv[fixed_loops]).max() if len(fixed_loops) else 0
    check(len(fixed_loops) > 0 and same, f"{label}: {len(fixed_loops)} R_f loop UVs bit-identical (max change {moved:g})")
    return d1 / d0


def region_loops(obj, group):
    """Loops of the polygons whose vertices all weigh >= 0.5 in `group`, and their loop triangles."""
    me = obj.data
    g = obj.vertex_groups[group].index
    w = np.zeros(len(me.vertices))
    for v in me.vertices:
        for x in v.groups:
            if x.group == g:
                w[v.index] = x.weight
    polys = [p for p in me.polygons if all(w[v] >= 0.5 for v in p.vertices)]
    loops = np.array([l for p in polys for l in p.loop_indices], np.int64)
    ids = {p.index for p in polys}
    tris = np.array([i for i, t in enumerate(me.loop_triangles) if t.polygon_index in ids], np.int64)
    return loops, tris


def run_unwrap(**kw):
    try:
        return bpy.ops.uvbrush.unwrap(**kw)
    except RuntimeError as e:  # an operator that reports ERROR raises in background mode
        return {"ERROR": str(e)}


def subdivided_cube(cuts):
    """A cube of (cuts + 1)^2 quads per side, the active object."""
    bpy.ops.mesh.primitive_cube_add(size=2)
    cube = bpy.context.active_object
    bm = bmesh.new()
    bm.from_mesh(cube.data)
    bmesh.ops.subdivide_edges(bm, edges=bm.edges[:], cuts=cuts, use_grid_fill=True)
    bm.to_mesh(cube.data)
    bm.free()
    return cube


def test_quad_cube_and_ngons(addon):
    print("== subdivided quad cube + a cylinder with 16-gon caps")
    clear_scene()
    cube = subdivided_cube(9)
    cube.data.uv_layers.new(name="Extra")
    before = {l.name: layer_uv(cube, l.name).copy() for l in cube.data.uv_layers}
    render_before = [l.name for l in cube.data.uv_layers if l.active_render]
    check(all(len(p.vertices) == 4 for p in cube.data.polygons), f"cube: {len(cube.data.polygons)} quads")
    select_only(cube)
    check(run_unwrap() == {"FINISHED"}, "cube: unwrap without groups finished")
    initial = layer_uv(cube).copy()
    r = __import__("json").loads(cube["uvbrush_report"])
    check(r["torn_polygons"] == 0 and r["seam_diagonals"] == 0, f"cube: no seam through a quad (torn {r['torn_polygons']})")
    co = np.array([v.co[:] for v in cube.data.vertices])
    paint(cube, "uvbrush_adjust", np.flatnonzero(np.linalg.norm(co - (1, 1, 1), axis=1) < 0.9))  # a corner
    paint(cube, "uvbrush_fixed", np.flatnonzero(co[:, 2] < -0.59))
    fixed_loops, fixed_tris = region_loops(cube, "uvbrush_fixed")
    _, adjust_tris = region_loops(cube, "uvbrush_adjust")
    adjust_tris = np.setdiff1d(adjust_tris, fixed_tris)  # a face in both regions is fixed
    check(run_unwrap(strength=2.0) == {"FINISHED"}, "cube: unwrap with groups finished")
    check_map(cube, initial, adjust_tris, fixed_loops, "cube")
    for name, uv in before.items():
        check(np.array_equal(layer_uv(cube, name), uv), f"cube: layer {name} untouched")
    check([l.name for l in cube.data.uv_layers if l.active_render] == render_before, "cube: render layer unchanged")
    r = __import__("json").loads(cube["uvbrush_report"])
    check(r["flipped"] == 0 and r["torn_polygons"] == 0, f"cube: report {addon.summary(r)}")

    for sides in (8, 16):
        bpy.ops.mesh.primitive_cylinder_add(vertices=sides, end_fill_type="NGON", depth=2)
        cyl = bpy.context.active_object
        check(max(len(p.vertices) for p in cyl.data.polygons) == sides, f"cylinder: has {sides}-gons")
        select_only(cyl)
        for domain in ("circle", "square"):
            check(run_unwrap(domain=domain) == {"FINISHED"}, f"cylinder {sides} {domain}: unwrap finished")
            uv = layer_uv(cyl)
            L, _ = triangles(cyl)
            r = __import__("json").loads(cyl["uvbrush_report"])
            ar = uv_areas(uv, L)
            print(f"  cylinder {sides} {domain}: {len(L)} triangles, {r['inserted_vertices']} inserted, "
                  f"{int((ar <= 0).sum())} flat, warnings {r['warnings']}")
            check((ar >= 0).all() and r["torn_polygons"] == 0, f"cylinder {sides} {domain}: polygons whole, none flipped")
            # a flat triangle only where the square needed a vertex inside a polygon, and then said
            check(int((ar <= 0).sum()) == r["flat_triangles"] and (r["flat_triangles"] == 0 or r["inserted_vertices"] > 0)
                  and (r["flat_triangles"] == 0) == (not any("no UV area" in w for w in r["warnings"])),
                  f"cylinder {sides} {domain}: {r['flat_triangles']} flat triangles, reported")
            if domain == "circle" or sides == 8:
                check(r["flat_triangles"] == 0, f"cylinder {sides} {domain}: every triangle has UV area")
        bpy.data.objects.remove(cyl, do_unlink=True)
    bpy.ops.mesh.primitive_cylinder_add(vertices=16, end_fill_type="NGON", depth=2, location=(4, 0, 0))

    # both selected: each object gets its own map
    cube.select_set(True)
    check(run_unwrap() == {"FINISHED"}, "cube + cylinder selected: both mapped")


def test_edit_mode_transforms_and_normals():
    print("== edit mode, a scaled object, inconsistent normals, a linked duplicate")
    clear_scene()
    cube = subdivided_cube(5)
    cube.scale = (3.0, 1.0, 1.0)  # stretch is measured in world space
    select_only(cube)
    bpy.ops.object.mode_set(mode="EDIT")
    check(run_unwrap() == {"FINISHED"}, "edit mode: unwrap finished")
    check(bpy.context.mode == "EDIT_MESH", "edit mode: back in edit mode")
    bpy.ops.object.mode_set(mode="OBJECT")
    check("uvbrush" in cube.data.uv_layers, "edit mode: the layer survives leaving edit mode")
    r = __import__("json").loads(cube["uvbrush_report"])
    check(r["flipped"] == 0 and r["L2"] < 1.5, f"scaled cube: {addon_summary(r)}")
    # one face reversed: the core reorients it; its UVs are mirrored in Blender, and the add-on says so
    bm = bmesh.new()
    bm.from_mesh(cube.data)
    bm.faces.ensure_lookup_table()
    bmesh.ops.reverse_faces(bm, faces=[bm.faces[0]])
    bm.to_mesh(cube.data)
    bm.free()
    check(run_unwrap() == {"FINISHED"}, "reversed face: unwrap finished")
    r = __import__("json").loads(cube["uvbrush_report"])
    check(0 < r["mirrored_triangles"] <= 2 and any("inconsistent" in w for w in r["warnings"]),
          f"reversed face: {r['mirrored_triangles']} mirrored triangles, said in the warnings")
    # a linked duplicate shares the mesh: mapped once
    dup = cube.copy()
    bpy.context.collection.objects.link(dup)
    cube.select_set(True)
    dup.select_set(True)
    check(run_unwrap() == {"FINISHED"}, "linked duplicate: unwrap finished")


def addon_summary(r):
    import uvbrush_blender
    return uvbrush_blender.summary(r)


def test_errors_are_reports():
    print("== bad input comes back as a report")
    clear_scene()
    bpy.ops.mesh.primitive_cube_add(size=1)
    a = bpy.context.active_object
    bpy.ops.mesh.primitive_cube_add(size=1, location=(3, 0, 0))
    b = bpy.context.active_object
    select_only(a)
    b.select_set(True)
    bpy.ops.object.join()  # one object, two components
    res = run_unwrap()
    # two parts are two charts of one atlas: side by side in [0, 1]^2, each in its own box
    check(res == {"FINISHED"}, f"two-part object: unwrap finished (an atlas of two charts): {res}")
    uv = layer_uv(a)
    check(uv.min() >= 0 and uv.max() <= 1, f"two-part object: UVs in [0, 1]^2 ({uv.min():.3f} .. {uv.max():.3f})")
    me = a.data
    side = np.array([me.vertices[l.vertex_index].co.x > 1.5 for l in me.loops])
    box0 = (uv[~side].min(0), uv[~side].max(0))
    box1 = (uv[side].min(0), uv[side].max(0))
    apart = (box0[1] <= box1[0]).any() or (box1[1] <= box0[0]).any()
    check(apart, f"two-part object: each cube in its own region ({box0}, {box1})")
    bpy.ops.object.select_all(action="DESELECT")
    bpy.ops.mesh.primitive_plane_add()
    plane = bpy.context.active_object
    plane.data.vertices[0].co = (float("nan"), 0, 0)
    res = run_unwrap()
    check("ERROR" in res and "nan" in res["ERROR"].lower(), f"a NaN vertex refused with a report: {res}")
    check("uvbrush" not in plane.data.uv_layers, "no layer written on failure")


def test_fandisk(addon, meshes, out):
    print("== fandisk from the shared meshes")
    path = os.path.join(meshes, "fandisk.obj")
    if not os.path.exists(path):
        return False
    clear_scene()
    bpy.ops.wm.obj_import(filepath=path)
    obj = bpy.context.selected_objects[0]
    select_only(obj)
    check(run_unwrap() == {"FINISHED"}, "fandisk: initial unwrap finished")
    initial = layer_uv(obj).copy()
    # paint: R_a = the crease faces (30 degrees), R_f = a ball at one end (the module's selectors)
    V, T, _, _, _ = addon.mesh_arrays(obj)
    p = addon.ub.Project(V, T)
    creases = p.sharp_faces(30)
    far = V[np.argmax(V[:, 0])]
    ball = p.sphere_faces(far, 0.15 * np.linalg.norm(V.max(0) - V.min(0)))
    paint(obj, "uvbrush_adjust", np.unique(T[creases]))
    paint(obj, "uvbrush_fixed", np.unique(T[ball]))
    fixed_loops, fixed_tris = region_loops(obj, "uvbrush_fixed")
    _, adjust_tris = region_loops(obj, "uvbrush_adjust")
    adjust_tris = np.setdiff1d(adjust_tris, fixed_tris)  # a face in both regions is fixed
    print(f"  R_a {len(adjust_tris)} triangles, R_f {len(fixed_loops) // 3} triangles")
    res = run_unwrap()
    check(res == {"FINISHED"}, "fandisk: unwrap with groups at the defaults finished")
    ratio = check_map(obj, initial, adjust_tris, fixed_loops, "fandisk")
    r = __import__("json").loads(obj["uvbrush_report"])
    print("  report: " + addon.summary(r))
    if out:
        render(obj, os.path.join(out, "blender_fandisk.png"))
    return ratio


def render(obj, path):
    mat = bpy.data.materials.new("uvbrush_checker")
    mat.use_nodes = True
    nt = mat.node_tree
    img = bpy.data.images.new("checker", 1024, 1024)
    img.generated_type = "COLOR_GRID"
    tex = nt.nodes.new("ShaderNodeTexImage")
    tex.image = img
    uvn = nt.nodes.new("ShaderNodeUVMap")
    uvn.uv_map = "uvbrush"
    nt.links.new(uvn.outputs["UV"], tex.inputs["Vector"])
    nt.links.new(tex.outputs["Color"], nt.nodes["Principled BSDF"].inputs["Base Color"])
    obj.data.materials.clear()
    obj.data.materials.append(mat)
    scene = bpy.context.scene
    bpy.ops.object.camera_add()
    cam = bpy.context.active_object
    scene.camera = cam
    bpy.ops.object.light_add(type="SUN", rotation=(0.6, 0.2, 0.8))
    bpy.context.active_object.data.energy = 4
    select_only(obj)
    # frame the object: camera along a diagonal, looking at the bounding-box centre
    import mathutils
    bb = [obj.matrix_world @ mathutils.Vector(c) for c in obj.bound_box]
    centre = sum(bb, mathutils.Vector()) / 8
    radius = max((c - centre).length for c in bb)
    direction = mathutils.Vector((1.0, -1.2, 0.8)).normalized()
    cam.location = centre + direction * radius * 2.6
    cam.rotation_euler = (centre - cam.location).to_track_quat("-Z", "Y").to_euler()
    scene.render.resolution_x, scene.render.resolution_y = 960, 720
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = 16
    scene.cycles.use_denoising = False  # Debian builds Cycles without OpenImageDenoise
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)
    check(os.path.exists(path), f"rendered {path}")


def main():
    import uvbrush_blender as addon
    addon.register()
    check(addon.ub is not None, f"the add-on imported the uvbrush module ({addon.IMPORT_ERROR or addon.ub.__file__})")
    test_quad_cube_and_ngons(addon)
    test_edit_mode_transforms_and_normals()
    test_errors_are_reports()
    ratio = test_fandisk(addon, args.meshes, args.out)
    addon.unregister()
    if failures:
        print(f"FAILED: {len(failures)} checks: " + "; ".join(failures))
        return 1
    if ratio is False:
        msg = f"SKIPPED LOUDLY: {args.meshes}/fandisk.obj is absent (../shared is not beside the repo)"
        print(msg)
        return 1 if os.environ.get("CI") == "true" else 77
    print("PASSED")
    return 0


try:
    code = main()
except Exception:
    traceback.print_exc()
    code = 1
sys.stdout.flush()
os._exit(code)
