"""uvbrush for Blender: a low-distortion UV map of the active mesh into the UV layer `uvbrush`, with
painted resolution. Faces whose vertices all weigh >= 0.5 in the vertex group `uvbrush_adjust` get
more texels (R_a); faces likewise in `uvbrush_fixed` keep the UVs of the initial map (R_f). Paint
them with weight paint or assign them in edit mode.

This file only reads the mesh, calls the uvbrush Python module (the same core as the CLI: every
default, range and rule is the module's) and writes the result back.
"""

bl_info = {
    "name": "uvbrush",
    "author": "uvbrush developers",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "3D View > Sidebar > uvbrush, UV Editor > Sidebar > uvbrush",
    "description": "Low-distortion UV maps with painted resolution (vertex groups uvbrush_adjust / uvbrush_fixed)",
    "category": "UV",
}

import json
import os
import sys

import bpy
import numpy as np

LAYER = "uvbrush"
ADJUST_GROUP = "uvbrush_adjust"
FIXED_GROUP = "uvbrush_fixed"
REPORT_KEY = "uvbrush_report"
IN_REGION = 0.5  # a face is in a region when all its vertices weigh at least this much


def import_module():
    """The uvbrush module: from sys.path, $UVBRUSH_PYTHONPATH, or the build/install it came with."""
    try:
        import uvbrush
        return uvbrush
    except ImportError:
        pass
    paths = [p for p in os.environ.get("UVBRUSH_PYTHONPATH", "").split(os.pathsep) if p]
    try:
        from . import _paths  # written by CMake next to the add-on: where the module was built / installed
        paths += _paths.MODULE_DIRS
    except ImportError:
        pass
    for p in paths:
        if p not in sys.path:
            sys.path.append(p)
    try:
        import uvbrush
        return uvbrush
    except ImportError as e:
        raise ImportError(f"the uvbrush Python module was not found ({e}); build uvbrush with pybind11 "
                          f"or set UVBRUSH_PYTHONPATH to the folder holding uvbrush*.so") from None


try:
    ub = import_module()
    IMPORT_ERROR = None
except ImportError as e:
    ub = None
    IMPORT_ERROR = str(e)


# ---------------------------------------------------------------- mesh <-> arrays

def _weights(obj, name):
    """Per-vertex weight in the vertex group `name` (0 where unassigned), or None without the group."""
    group = obj.vertex_groups.get(name)
    if group is None:
        return None
    w = np.zeros(len(obj.data.vertices))
    gi = group.index
    for v in obj.data.vertices:
        for g in v.groups:
            if g.group == gi:
                w[v.index] = g.weight
                break
    return w


def mesh_arrays(obj):
    """World-space positions, Blender's own triangulation of every polygon (n-gons included), the
    loop of each triangle corner, the polygon of each triangle, and the diagonals the triangulation
    added inside polygons (the seams must stay off them: a polygon has one UV per corner)."""
    me = obj.data
    n = len(me.vertices)
    co = np.empty(3 * n)
    me.vertices.foreach_get("co", co)
    M = np.array(obj.matrix_world)
    V = co.reshape(-1, 3) @ M[:3, :3].T + M[:3, 3]
    me.calc_loop_triangles()
    nt = len(me.loop_triangles)
    tri = np.empty(3 * nt, np.int32)
    me.loop_triangles.foreach_get("vertices", tri)
    loops = np.empty(3 * nt, np.int32)
    me.loop_triangles.foreach_get("loops", loops)
    poly = np.empty(nt, np.int32)
    me.loop_triangles.foreach_get("polygon_index", poly)
    T = tri.reshape(-1, 3)
    edges = np.empty(2 * len(me.edges), np.int32)
    me.edges.foreach_get("vertices", edges)
    E = np.sort(edges.reshape(-1, 2), axis=1).astype(np.int64)
    TE = np.sort(np.concatenate([T[:, [0, 1]], T[:, [1, 2]], T[:, [2, 0]]]), axis=1).astype(np.int64)
    inner = TE[~np.isin(TE[:, 0] * n + TE[:, 1], E[:, 0] * n + E[:, 1])]
    diagonals = np.unique(inner, axis=0).astype(np.int32) if len(inner) else np.zeros((0, 2), np.int32)
    return V, T, loops.reshape(-1, 3), poly, diagonals


def region_triangles(obj, group, poly):
    """Triangles whose polygon has every vertex at weight >= IN_REGION in `group`."""
    w = _weights(obj, group)
    if w is None:
        return np.zeros(0, np.int32)
    me = obj.data
    loop_vertex = np.empty(len(me.loops), np.int32)
    me.loops.foreach_get("vertex_index", loop_vertex)
    start = np.empty(len(me.polygons), np.int32)
    me.polygons.foreach_get("loop_start", start)
    total = np.empty(len(me.polygons), np.int32)
    me.polygons.foreach_get("loop_total", total)
    ok = w[loop_vertex] >= IN_REGION
    in_poly = np.array([ok[s:s + t].all() for s, t in zip(start, total)], bool) if len(start) else np.zeros(0, bool)
    return np.flatnonzero(in_poly[poly]).astype(np.int32)


def polygon_of_loop(me):
    start = np.empty(len(me.polygons), np.int32)
    me.polygons.foreach_get("loop_start", start)
    total = np.empty(len(me.polygons), np.int32)
    me.polygons.foreach_get("loop_total", total)
    order = np.argsort(start, kind="stable")
    out = np.empty(len(me.loops), np.int32)
    out[np.concatenate([np.arange(start[p], start[p] + total[p]) for p in order]) if len(order) else []] = \
        np.repeat(order, total[order])
    return out


def loop_uvs(result, T, loops, n_loops):
    """The map's UV at every loop. Returns (uv per loop, loops whose triangles disagree)."""
    faces, uv, vm, parent = result.faces, result.uv, result.vmapping, result.face_parent
    out = np.full((n_loops, 2), np.nan)
    seen = np.zeros(n_loops, bool)
    torn = np.zeros(n_loops, bool)
    Tv, Tl, ov = T[parent], loops[parent], vm[faces]
    for j in range(3):        # corner of the input triangle
        for k in range(3):    # corner of the output face (a sub-face when vertex insertion split it)
            hit = ov[:, k] == Tv[:, j]
            lid, val = Tl[hit, j], uv[faces[hit, k]]
            again = seen[lid]
            torn[lid[again]] |= (out[lid[again]] != val[again]).any(axis=1)
            out[lid[~again]] = val[~again]
            seen[lid] = True
    return out, torn


# ---------------------------------------------------------------- the operator

def unwrap_object(obj, options):
    """Maps one mesh object into its `uvbrush` UV layer; returns the report dict."""
    me = obj.data
    V, T, loops, poly, diagonals = mesh_arrays(obj)
    if len(T) == 0:
        raise ub.InvalidInput("the mesh has no faces")
    adjust = region_triangles(obj, ADJUST_GROUP, poly)
    fixed = region_triangles(obj, FIXED_GROUP, poly)
    param = {"domain": options["domain"], "grid": options["grid"], "avoid_edges": diagonals}
    initial = ub.parameterize(V, T, **param)
    result = initial
    if len(adjust) or len(fixed):
        result = ub.assist(V, T, adjust=adjust, fixed=fixed, init=initial,
                           solver=options["solver"], strength=options["strength"])
    uv, torn = loop_uvs(result, T, loops, len(me.loops))
    if np.isnan(uv).any():
        raise ub.SolverError(f"{int(np.isnan(uv).any(axis=1).sum())} corners got no UV")

    # Blender keeps one UV per polygon corner: where vertex insertion had to add a vertex inside a
    # polygon (a fan diagonal with both ends on one side of the square), Blender's triangles of that
    # polygon lose it and lie flat in UV. Counted and said, never hidden.
    a, b, c = uv[loops[:, 0]], uv[loops[:, 1]], uv[loops[:, 2]]
    uv_area = 0.5 * ((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))
    if (uv_area < 0).sum() > len(uv_area) / 2:
        # the repair kept the orientation of Blender's first polygon, the minority: mirror the map
        # (u -> 1 - u) so that only the polygons facing against the rest are mirrored
        uv[:, 0] = 1.0 - uv[:, 0]
        uv_area = -uv_area
    flat = np.abs(uv_area) <= 1e-14
    mirrored = uv_area < -1e-14
    warnings = list(result.warnings)
    for group, tris in ((ADJUST_GROUP, adjust), (FIXED_GROUP, fixed)):
        if obj.vertex_groups.get(group) is not None and len(tris) == 0:
            warnings.append(f"vertex group {group} has no polygon whose vertices all weigh >= {IN_REGION}")
    if mirrored.any():
        warnings.append(f"{int(mirrored.sum())} triangles face against their neighbours, so their UVs are mirrored: the "
                        "normals are inconsistent (Mesh > Normals > Recalculate Outside)")
    if flat.any():
        warnings.append(f"{int(flat.sum())} triangles of {len(np.unique(poly[flat]))} polygons have no UV area: the square "
                        "needed a vertex inside them, which Blender cannot store (triangulate them, Ctrl+T, or use the "
                        "circle domain)")
    layer = me.uv_layers.get(LAYER)
    if layer is None:
        if len(me.uv_layers) >= 8:
            raise ub.InvalidInput(f"the mesh already has 8 UV layers (Blender's limit); remove one for '{LAYER}'")
        layer = me.uv_layers.new(name=LAYER, do_init=False)
    layer.data.foreach_set("uv", uv.astype(np.float32).ravel())
    me.uv_layers.active = layer
    me.update()

    m = result.metrics
    report = {
        "object": obj.name,
        "solver": options["solver"] if result is not initial else None,
        "L2_initial": initial.metrics["L2_stretch"],
        "L2": m["L2_stretch"],
        "Linf": m["Linf_stretch"],
        "flipped": m["flipped"],
        "adjust": result.adjust,
        "fixed": result.fixed,
        "cut_edges": initial.cut.get("cut_edges", 0),
        "seam_diagonals": initial.cut.get("avoided_cut", 0),
        "torn_polygons": int(len(np.unique(polygon_of_loop(me)[torn]))),
        "inserted_vertices": initial.cut.get("inserted_vertices", 0),
        "flat_triangles": int(flat.sum()),
        "mirrored_triangles": int(mirrored.sum()),
        "warnings": warnings,
    }
    obj[REPORT_KEY] = json.dumps(report)
    return report


def summary(r):
    s = f"{r['object']}: L2 stretch {r['L2_initial']:.3f}"
    if r["solver"]:
        s += f" -> {r['L2']:.3f} ({r['solver']})"
    s += f", {r['flipped']} flipped"
    if r["adjust"] and r["adjust"]["faces"] and r["adjust"]["density_before"] > 0:
        a = r["adjust"]
        s += f", R_a texel density x{a['density_after'] / a['density_before']:.2f}"
    if r["fixed"] and r["fixed"]["faces"]:
        s += f", R_f {r['fixed']['faces']} faces kept"
    return s


# The core's defaults. Without the module the add-on only shows why it cannot run, so the stand-in
# values below are never used for a map.
_D = ub.defaults() if ub else {"param": {"domain": "square", "grid": 2}, "assist": {"solver": "descent", "strength": 0.0},
                               "grid_min": 2, "grid_max": 2}


class UVBRUSH_Settings(bpy.types.PropertyGroup):
    solver: bpy.props.EnumProperty(
        name="Solver", default=_D["assist"]["solver"],
        items=[("descent", "Descent", "Nonlinear descent on the weighted stretch (best quality)"),
               ("spring", "Spring", "Spring-model re-solve (fast)")])
    strength: bpy.props.FloatProperty(name="Strength", default=_D["assist"]["strength"], soft_min=0.1, soft_max=4.0,
                                      description="Multiplies the R_a weight: more texels in uvbrush_adjust")
    domain: bpy.props.EnumProperty(
        name="Domain", default=_D["param"]["domain"],
        items=[("square", "Square", "The unit square (geometry-image boundary)"), ("circle", "Circle", "The unit circle")])
    grid: bpy.props.IntProperty(name="Grid", default=_D["param"]["grid"], soft_min=2, soft_max=4097,
                                description="Geometry-image size the square boundary is quantised for")


class UVBRUSH_OT_unwrap(bpy.types.Operator):
    """Map the selected mesh objects into the UV layer 'uvbrush' (made active); vertex groups
    uvbrush_adjust / uvbrush_fixed paint the regions"""
    bl_idname = "uvbrush.unwrap"
    bl_label = "uvbrush Unwrap"
    bl_options = {"REGISTER", "UNDO"}

    solver: UVBRUSH_Settings.__annotations__["solver"]
    strength: UVBRUSH_Settings.__annotations__["strength"]
    domain: UVBRUSH_Settings.__annotations__["domain"]
    grid: UVBRUSH_Settings.__annotations__["grid"]

    @classmethod
    def poll(cls, context):
        return context.active_object is not None and context.active_object.type == "MESH"

    def execute(self, context):
        if ub is None:
            self.report({"ERROR"}, "uvbrush: " + IMPORT_ERROR)
            return {"CANCELLED"}
        objects = [o for o in context.selected_objects if o.type == "MESH"]
        if context.active_object not in objects:
            objects.insert(0, context.active_object)
        seen, unique = set(), []
        for o in objects:  # linked duplicates share one mesh: map it once
            if o.data.as_pointer() not in seen:
                seen.add(o.data.as_pointer())
                unique.append(o)
        objects = unique
        edit = context.mode == "EDIT_MESH"
        options = {"solver": self.solver, "strength": self.strength, "domain": self.domain, "grid": self.grid}
        done, failed = [], []
        try:
            if edit:
                bpy.ops.object.mode_set(mode="OBJECT")  # the mesh data, not the edit copy, gets the UVs
            for obj in objects:
                try:
                    done.append(unwrap_object(obj, options))
                except ub.Error as e:
                    failed.append(f"{obj.name}: {e}")
                except Exception as e:  # never a traceback in the UI
                    failed.append(f"{obj.name}: {type(e).__name__}: {e}")
        finally:
            if edit:
                bpy.ops.object.mode_set(mode="EDIT")
        for r in done:
            try:
                self.report({"INFO"}, "uvbrush: " + summary(r))
            except Exception as e:  # a report must never become a traceback
                self.report({"INFO"}, f"uvbrush: {r.get('object')}: mapped ({type(e).__name__} in the summary)")
            for w in r["warnings"]:
                self.report({"WARNING"}, f"uvbrush: {r['object']}: {w}")
            if r["torn_polygons"]:
                self.report({"WARNING"}, f"uvbrush: {r['object']}: {r['torn_polygons']} polygons lie across a seam "
                                         "the topology needed; their UVs come from one side")
        if len(objects) > 1:
            self.report({"INFO"}, f"uvbrush: {len(done)} of {len(objects)} meshes mapped, each onto its own unit square")
        for f in failed:
            self.report({"ERROR"}, "uvbrush: " + f)
        return {"FINISHED"} if done else {"CANCELLED"}


class UVBRUSH_OT_add_groups(bpy.types.Operator):
    """Add the vertex groups uvbrush_adjust and uvbrush_fixed to the active object (paint them)"""
    bl_idname = "uvbrush.add_groups"
    bl_label = "Add Region Groups"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return context.active_object is not None and context.active_object.type == "MESH"

    def execute(self, context):
        obj = context.active_object
        for name in (ADJUST_GROUP, FIXED_GROUP):
            if obj.vertex_groups.get(name) is None:
                obj.vertex_groups.new(name=name)
        return {"FINISHED"}


def draw_panel(layout, context):
    if ub is None:
        layout.label(text="uvbrush module not found", icon="ERROR")
        return
    s = context.scene.uvbrush
    col = layout.column(align=True)
    col.prop(s, "solver")
    col.prop(s, "strength")
    col.prop(s, "domain")
    col.prop(s, "grid")
    op = layout.operator(UVBRUSH_OT_unwrap.bl_idname, icon="UV")
    op.solver, op.strength, op.domain, op.grid = s.solver, s.strength, s.domain, s.grid
    layout.operator(UVBRUSH_OT_add_groups.bl_idname, icon="GROUP_VERTEX")
    obj = context.active_object
    if obj is None or REPORT_KEY not in obj:
        return
    try:
        draw_report(layout.box(), json.loads(obj[REPORT_KEY]))
    except Exception:  # a report of another version: say so, never fail the redraw
        layout.label(text="last report unreadable: unwrap again", icon="ERROR")


def draw_report(box, r):
    box.label(text=f"L2 stretch {r['L2_initial']:.3f}" + (f" -> {r['L2']:.3f}" if r["solver"] else ""))
    box.label(text=f"Linf {r['Linf']:.2f}, flipped {r['flipped']}")
    if r["adjust"] and r["adjust"]["faces"]:
        a = r["adjust"]
        box.label(text=f"R_a {a['faces']} faces: density {a['density_before']:.2f} -> {a['density_after']:.2f}")
    if r["fixed"] and r["fixed"]["faces"]:
        box.label(text=f"R_f {r['fixed']['faces']} faces, max UV change {r['fixed']['max_uv_change']:.3g}")
    box.label(text=f"seam: {r['cut_edges']} edges")
    for w in r["warnings"]:
        box.label(text=w, icon="ERROR")


class _SidebarPanel:
    bl_label = "uvbrush"
    bl_region_type = "UI"
    bl_category = "uvbrush"

    def draw(self, context):
        draw_panel(self.layout, context)


class UVBRUSH_PT_view3d(_SidebarPanel, bpy.types.Panel):
    bl_space_type = "VIEW_3D"


class UVBRUSH_PT_uv(_SidebarPanel, bpy.types.Panel):
    bl_space_type = "IMAGE_EDITOR"


def menu_entry(self, context):
    self.layout.operator(UVBRUSH_OT_unwrap.bl_idname)


CLASSES = (UVBRUSH_Settings, UVBRUSH_OT_unwrap, UVBRUSH_OT_add_groups, UVBRUSH_PT_view3d, UVBRUSH_PT_uv)


def register():
    for c in CLASSES:
        bpy.utils.register_class(c)
    bpy.types.Scene.uvbrush = bpy.props.PointerProperty(type=UVBRUSH_Settings)
    bpy.types.VIEW3D_MT_uv_map.append(menu_entry)


def unregister():
    bpy.types.VIEW3D_MT_uv_map.remove(menu_entry)
    del bpy.types.Scene.uvbrush
    for c in reversed(CLASSES):
        bpy.utils.unregister_class(c)
