"""The Python module on real meshes: figures equal to the CLI's, xatlas-style outputs, invariants
(flip-free maps in the unit square, R_f bit-identical, watertight remesh), errors, the GIL."""
import os
import threading
import time

import numpy as np
import pytest

import uvbrush
from conftest import run_cli, shared_mesh, signed_areas


def test_module_is_the_built_one():
    assert uvbrush.__version__
    want = os.environ.get("PYTHONPATH", "").split(os.pathsep)[0]
    if want:
        assert os.path.dirname(os.path.abspath(uvbrush.__file__)) == os.path.abspath(want)
    assert issubclass(uvbrush.InvalidOption, uvbrush.InvalidInput)
    assert issubclass(uvbrush.InvalidInput, ValueError) and issubclass(uvbrush.InvalidInput, uvbrush.Error)
    assert issubclass(uvbrush.FileError, OSError) and issubclass(uvbrush.SolverError, RuntimeError)


def test_generated_cube_maps_flip_free_into_the_square():
    V, F = uvbrush.generate("cube", 30)
    assert V.shape == (5402, 3) and V.dtype == np.float64
    assert F.shape == (10800, 3) and F.dtype == np.int32 and F.flags["C_CONTIGUOUS"]
    r = uvbrush.parameterize(V, F)
    assert r.metrics["flipped"] == 0 and r.metrics["L2_stretch"] < 1.3
    assert r.cut["was_cut"] and r.cut["cut_edges"] > 0
    assert r.uv.min() >= 0 and r.uv.max() <= 1
    assert (signed_areas(r.uv, r.faces) > 0).all()
    # xatlas-style: output vertex i is input vertex vmapping[i]
    vm = r.vmapping
    assert vm.shape == (r.uv.shape[0],) and vm.min() >= 0 and vm.max() < V.shape[0]
    np.testing.assert_array_equal(r.vertices, V[vm])
    np.testing.assert_array_equal(vm[r.faces], F[r.face_parent])
    # the cut duplicates seam vertices: more output vertices than input ones, every input vertex used
    assert r.uv.shape[0] > V.shape[0] and len(np.unique(vm)) == V.shape[0]


def test_save_and_load_round_trip(tmp_path):
    V, F = uvbrush.generate("torus", 16)
    r = uvbrush.parameterize(V, F)
    path = str(tmp_path / "t.obj")
    uvbrush.save(path, r.vertices, r.faces, uv=r.uv)
    V2, F2 = uvbrush.load(path)
    assert F2.shape == r.faces.shape
    # positions are written with round-trip precision and seam copies are welded back on load
    # (their rows stay: the file's vertex list is kept, the faces use the first copy)
    assert V2.shape[0] == r.vertices.shape[0] and len(np.unique(F2)) == V.shape[0]
    np.testing.assert_array_equal(np.unique(V2, axis=0), np.unique(V, axis=0))
    np.testing.assert_array_equal(V2[F2], r.vertices[r.faces])
    with pytest.raises(uvbrush.InvalidOption, match="cannot write '.stl'"):
        uvbrush.save(str(tmp_path / "t.stl"), V, F)
    for ext in ("glb", "ply"):  # the format of the extension, read back as the same surface
        uvbrush.save(tmp_path / ("t." + ext), r.vertices, r.faces, uv=r.uv)
        V3, F3 = uvbrush.load(tmp_path / ("t." + ext))
        assert F3.shape == r.faces.shape
    with pytest.raises(uvbrush.InvalidInput, match="uv"):
        uvbrush.save(path, V, F, uv=np.zeros((3, 2)))


def test_fandisk_equals_the_cli(fandisk, tmp_path):
    path, V, F = fandisk
    r = uvbrush.parameterize(V, F)
    cli_param = run_cli("param", path, "-o", str(tmp_path / "p.obj"), "--json")
    # Without tune_process() the module's OpenBLAS runs on its own threads, which may change the
    # last bits (README): equal to 1e-12 relative, not to the bit. Linf is one triangle's stretch,
    # the most sensitive figure (measured: 3.6e-13 relative on fandisk).
    assert r.metrics["L2_stretch"] == pytest.approx(cli_param["L2_stretch"], rel=1e-12)
    assert r.metrics["Linf_stretch"] == pytest.approx(cli_param["Linf_stretch"], rel=1e-12)
    assert r.cut["cut_edges"] == cli_param["cut_edges"]

    creases = r.project.sharp_faces(30)
    assert len(creases) == 1426
    a = uvbrush.assist(V, F, adjust=creases, init=r)
    cli_assist = run_cli("assist", path, "--adjust-sharp", "30", "-o", str(tmp_path / "a.obj"), "--json")
    assert a.metrics["L2_stretch"] == pytest.approx(cli_assist["L2_stretch"], rel=1e-12)
    assert a.adjust["density_after"] == pytest.approx(cli_assist["adjust"]["density_after"], rel=1e-12)
    assert a.adjust["density_after"] > 1.5 * a.adjust["density_before"]
    assert a.metrics["flipped"] == 0 and (signed_areas(a.uv, a.faces) > 0).all()
    # the assisted map lives on the same output vertices as the initial one
    np.testing.assert_array_equal(a.faces, r.faces)
    np.testing.assert_array_equal(a.vmapping, r.vmapping)


def test_tuned_module_equals_the_cli_to_the_bit(fandisk, tmp_path):
    # tune_process() changes the interpreter: in a child process, not in this one.
    import subprocess
    import sys
    path = fandisk[0]
    code = ("import json, uvbrush; uvbrush.tune_process(); V, F = uvbrush.load(%r); r = uvbrush.parameterize(V, F); "
            "print(json.dumps([r.metrics['L2_stretch'], r.metrics['Linf_stretch']]))" % path)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=os.environ.copy())
    l2, linf = __import__("json").loads(out.stdout.strip().splitlines()[-1])
    cli = run_cli("param", path, "-o", str(tmp_path / "p.obj"), "--json")
    assert l2 == cli["L2_stretch"] and linf == cli["Linf_stretch"]


def test_fixed_region_is_bit_identical_for_both_solvers(fandisk):
    _, V, F = fandisk
    p = uvbrush.Project(V, F)
    r = p.map()
    adjust = p.sharp_faces(30)
    fixed = p.sphere_faces([2.6, 15, -0.9], 1.5)
    assert len(fixed) > 50
    corners = r.faces[np.isin(r.face_parent, fixed)].ravel()
    for solver in ("descent", "spring"):
        a = p.assist(adjust, fixed, solver=solver)
        assert a.slot == solver and a.fixed["faces"] > 0
        np.testing.assert_array_equal(a.uv[corners], r.uv[corners])  # bit-identical
        assert a.metrics["flipped"] == 0
        assert a.adjust["density_after"] > a.adjust["density_before"]


def test_remesh_is_watertight_and_requantized(fandisk):
    _, V, F = fandisk
    r = uvbrush.parameterize(V, F)
    for n in (45, 257):
        g = uvbrush.remesh(r, n)
        V2, F2, uv2 = g
        assert uv2.shape == F2.shape + (2,) and uv2.min() >= 0 and uv2.max() <= 1
        rep = g.report
        assert rep["manifold"] and rep["genus"] == 0 and rep["boundary_loops"] == 0 and rep["topology_kept"]
        assert rep["requantized"] == (n != 257)
        # closed: every edge in exactly two faces
        e = np.sort(np.concatenate([F2[:, [0, 1]], F2[:, [1, 2]], F2[:, [2, 0]]]), axis=1)
        _, counts = np.unique(e, axis=0, return_counts=True)
        assert (counts == 2).all()
        assert g.image.shape == (n, n, 3)
        assert rep["hausdorff"]["max_pct_diag"] < 5
    np.testing.assert_array_equal(g.V, V2)


def test_hausdorff_of_a_mesh_with_itself_is_zero():
    V, F = uvbrush.generate("sphere", 8)
    h = uvbrush.hausdorff(V, F, V, F, samples=2000)
    assert h["max"] < 1e-12 and h["samples_a"] >= 2000
    V2 = V * 1.01
    assert uvbrush.hausdorff(V, F, V2, F, samples=2000)["max"] == pytest.approx(0.01, rel=0.05)


def test_project_preview_grids_and_stale_maps():
    V, F = uvbrush.generate("cube", 12)
    p = uvbrush.Project(V, F)
    assert p.initial is None
    with pytest.raises(uvbrush.InvalidInput, match="initial map"):
        p.assist([0, 1])
    r = p.map()
    g = p.grid_support()
    assert g["quantum"] >= 1 and 23 in g["suggested"]
    ball = p.sphere_faces([1, 1, 1], 0.6)
    pv = p.preview(ball)
    assert pv.slot == "preview" and pv.adjust["density_after"] > pv.adjust["density_before"]
    rm = p.remesh("preview", grid=33, evaluate=False)
    assert rm.report["map"] == "preview" and "hausdorff" not in rm.report
    p.map(grid=65)  # maps again: the old map cannot be remeshed as if it were current
    with pytest.raises(uvbrush.InvalidInput, match="no longer"):
        uvbrush.remesh(r, 33)


def test_errors_are_the_clis_categories(tmp_path):
    V, F = uvbrush.generate("cube", 4)
    with pytest.raises(uvbrush.InvalidOption, match="domain"):
        uvbrush.parameterize(V, F, domain="hexagon")
    with pytest.raises(uvbrush.InvalidOption, match="unknown"):
        uvbrush.parameterize(V, F, gird=64)
    with pytest.raises(uvbrush.InvalidOption, match="grid"):
        uvbrush.parameterize(V, F, grid=1)
    with pytest.raises(uvbrush.InvalidInput, match="n x 3"):
        uvbrush.parameterize(V[:, :2], F)
    with pytest.raises(uvbrush.InvalidInput, match="integers"):
        uvbrush.parameterize(V, F.astype(float))
    bad = V.copy()
    bad[3, 1] = np.nan
    with pytest.raises(uvbrush.InvalidInput, match="(?i)nan|finite"):
        uvbrush.parameterize(bad, F)
    with pytest.raises(uvbrush.InvalidInput, match="out of range"):
        uvbrush.assist(V, F, adjust=[len(F) + 5])
    with pytest.raises(uvbrush.InvalidInput, match="empty"):
        uvbrush.assist(V, F)
    other_V, other_F = uvbrush.generate("cube", 5)
    with pytest.raises(uvbrush.InvalidInput, match="another mesh"):
        uvbrush.assist(other_V, other_F, adjust=[0], init=uvbrush.parameterize(V, F))
    with pytest.raises(uvbrush.FileError, match="not found"):
        uvbrush.load(str(tmp_path / "missing.obj"))
    junk = tmp_path / "junk.off"
    junk.write_text("OFF\n3 1 0\n0 0 0\n1 0\n")
    with pytest.raises(uvbrush.FileError):
        uvbrush.load(str(junk))
    with pytest.raises(uvbrush.InvalidInput):
        uvbrush.generate("dodecahedron")


def test_long_calls_release_the_gil():
    V, F = uvbrush.generate("cube", 40)
    ticks = 0
    done = threading.Event()

    def work():
        uvbrush.parameterize(V, F)
        done.set()

    t = threading.Thread(target=work)
    t.start()
    while not done.is_set():
        ticks += 1
        time.sleep(0.001)
    t.join()
    assert ticks > 20  # the main thread ran while the map was being computed


def fan_cylinder(sides=16, rings=2):
    """A closed cylinder whose caps are triangle fans without a centre vertex (what a front end
    makes of an n-gon): the square needs vertices inserted inside the fans."""
    t = np.linspace(0, 2 * np.pi, sides, endpoint=False)
    V = np.array([[np.cos(a), np.sin(a), z] for z in np.linspace(-1, 1, rings) for a in t])
    F = []
    for r in range(rings - 1):
        for i in range(sides):
            a, b = r * sides + i, r * sides + (i + 1) % sides
            F += [[a, b, b + sides], [a, b + sides, a + sides]]
    top = (rings - 1) * sides
    F += [[0, i + 1, i] for i in range(1, sides - 1)]          # bottom fan, facing down
    F += [[top, top + i, top + i + 1] for i in range(1, sides - 1)]  # top fan, facing up
    return V, np.array(F, np.int32)


def test_inserted_vertices_have_no_input_vertex():
    V, F = fan_cylinder()
    r = uvbrush.parameterize(V, F)
    assert r.cut["inserted_vertices"] > 0
    vm = r.vmapping
    inserted = vm < 0
    assert inserted.any() and (vm[~inserted] < len(V)).all()
    np.testing.assert_array_equal(r.vertices[~inserted], V[vm[~inserted]])
    mv, mf = r.mesh  # the map's mesh: the input plus the inserted midpoints
    assert len(mv) == len(V) + r.cut["inserted_vertices"] and len(mf) > len(F)
    assert (signed_areas(r.uv, r.faces) > 0).all()
    assert set(np.unique(r.face_parent)) == set(range(len(F)))


def test_cut_controls_avoid_edges_and_seams():
    V, F = uvbrush.generate("cube", 10)
    diagonals = np.array([sorted(set(F[i]) & set(F[i + 1])) for i in range(0, len(F), 2)])
    r = uvbrush.parameterize(V, F, avoid_edges=diagonals)
    assert r.cut["avoided_cut"] == 0 and r.metrics["flipped"] == 0
    with pytest.raises(uvbrush.InvalidInput, match="not joined by an edge"):
        uvbrush.parameterize(V, F, avoid_edges=[[0, 5000]])
    # a user seam between two far vertices is put on the cut
    a, b = int(np.argmin(V.sum(1))), int(np.argmax(V.sum(1)))
    s = uvbrush.parameterize(V, F, seams=[[a, b]])
    assert s.cut["seams_honoured"] == 1 and s.cut["seams_refused"] == []
    seam_uvs = {tuple(s.uv[i]) for i in np.flatnonzero(s.vmapping == a)}
    assert len(seam_uvs) >= 1 and s.metrics["flipped"] == 0


def test_reports_echo_what_ran():
    V, F = uvbrush.generate("cube", 8)
    p = uvbrush.Project(V, F)
    p.map(grid=65)
    assert p.initial.metrics["options"]["grid"] == 65
    pv = p.preview(p.sphere_faces([1, 1, 1], 0.5), strength=2.0)
    assert pv.metrics["options"]["spring_iterations"] == 1 and pv.metrics["strength"] == 2.0
    a = p.assist(p.sphere_faces([1, 1, 1], 0.5), fixed=p.sphere_faces([1, 1, 1], 0.3))
    assert any("both regions" in w for w in a.warnings)
    rm = p.remesh("descent", grid=33)
    assert rm.report["adjust_faces"] > 0 and "hausdorff_adjust" in rm.report
    # every remesh corner's UV is a grid point whose geometry-image sample is that corner's vertex
    ij = np.rint(rm.uv * 32).astype(int)
    np.testing.assert_array_equal(rm.image[ij[..., 1], ij[..., 0]], rm.V[rm.F])


def test_bad_arguments_are_typed_errors(tmp_path):
    V, F = uvbrush.generate("cube", 4)
    r = uvbrush.parameterize(V.astype(np.longdouble), F)  # converted, not a crash
    assert r.metrics["flipped"] == 0
    bad = F.copy()
    bad[0, 0] = -1
    with pytest.raises(uvbrush.InvalidInput, match="outside"):
        uvbrush.hausdorff(V, F, V, bad)
    with pytest.raises(uvbrush.InvalidInput, match="outside"):
        uvbrush.hausdorff(V, F + 1, V, F)
    nanV = V.copy()
    nanV[0, 0] = np.inf
    with pytest.raises(uvbrush.InvalidInput, match="NaN or Inf"):
        uvbrush.hausdorff(nanV, F, V, F)
    with pytest.raises(uvbrush.InvalidOption, match="samples"):
        uvbrush.hausdorff(V, F, V, F, samples="abc")
    with pytest.raises(uvbrush.InvalidOption, match="NaN"):
        uvbrush.parameterize(V, F, eta=float("nan"))
    with pytest.raises(uvbrush.InvalidInput, match="outside"):
        uvbrush.save(str(tmp_path / "x.obj"), V, [[0, 1, len(V)]])
    assert not (tmp_path / "x.obj").exists()
    with pytest.raises(uvbrush.InvalidInput, match="uvbrush.Map"):
        uvbrush.assist(V, F, adjust=[0], init="x")
    with pytest.raises(uvbrush.InvalidOption, match="not both"):
        uvbrush.remesh(r, 33, grid=65)
    with pytest.raises(uvbrush.FileError, match="not found"):
        uvbrush.load(tmp_path / "missing")
    uvbrush.save(tmp_path / "ok.obj", V, F)  # os.PathLike paths
    assert uvbrush.load(tmp_path / "ok.obj")[1].shape == F.shape


def test_named_groups_get_their_own_ratio():
    V, F = uvbrush.generate("cube", 16)
    p = uvbrush.Project(V, F)
    p.map()
    a_faces, b_faces = p.sphere_faces([1, 1, 1], 0.6), p.sphere_faces([-1, -1, -1], 0.6)
    a = p.assist(groups=[{"name": "a", "faces": a_faces, "adjust_ratio": 2.0},
                         {"name": "b", "faces": list(map(int, b_faces)), "adjust_ratio": 3.0}])
    groups = {g["name"]: g for g in a.metrics["adjust_ratio"]["groups"]}
    assert set(groups) == {"a", "b"}
    for name, want in (("a", 2.0), ("b", 3.0)):
        assert groups[name]["requested"] == want
        assert abs(groups[name]["achieved"] / want - 1) <= 0.05, groups[name]
    assert a.metrics["flipped"] == 0 and a.adjust["faces"] == len(a_faces) + len(b_faces)
    with pytest.raises(uvbrush.InvalidInput):
        p.assist(groups={"a": a_faces})
    with pytest.raises(uvbrush.InvalidInput):
        p.assist(groups=[{"name": "a", "faces": a_faces}, {"name": "b", "faces": a_faces}])  # a face in two groups
    with pytest.raises(uvbrush.InvalidInput, match="unknown key"):
        p.assist(groups=[{"name": "a", "faces": a_faces, "ratio": 2}])


def test_two_parts_and_a_bow_tie_make_an_atlas():
    V, F = uvbrush.generate("cube", 4)
    V2 = np.vstack([V, V + [5, 0, 0]])
    F2 = np.vstack([F, F + len(V)])
    p = uvbrush.Project(V2, F2)
    assert p.parts == 2 and p.repair_records == []
    r = p.map()
    assert r.metrics["flipped"] == 0 and r.uv.min() >= 0 and r.uv.max() <= 1
    assert r.metrics["parts"] == 2 and len(r.metrics["charts"]) == 2
    a, b = (c["uv_box"] for c in r.metrics["charts"])
    assert a[2] <= b[0] or b[2] <= a[0] or a[3] <= b[1] or b[3] <= a[1]
    rm = p.remesh(grid=17, evaluate=False)
    assert rm.report["components"] == 2 and rm.report["manifold"]
    with pytest.raises(uvbrush.InvalidInput, match="2 parts"):
        p.assist([0, 1])
    # two triangles touching at one vertex: split, recorded
    q = uvbrush.Project(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0.0]]), np.array([[0, 1, 2], [0, 3, 4]]))
    assert q.parts == 2
    assert [x["kind"] for x in q.repair_records] == ["non_manifold_vertex"]
