"""The compiled kernels (nprcli/kernels, used from 200k faces) against the numpy code they
stand in for, on small meshes with ``NPR_JIT=1``: edge tables, refinement's masks and errors,
and whole refinements. Corner groups are checked both ways in test_corner_groups."""

import numpy as np
import pytest

from nprcli import jit
from nprcli.camera import Camera
from nprcli.mesh import refine as R
from nprcli.mesh.mesh import Mesh
from nprcli.mesh.topology import edge_table, half_dtype
from tests.support import MODELS


def both(monkeypatch, fn):
    """(numpy result, compiled result) of fn()."""
    monkeypatch.setenv("NPR_JIT", "0")
    a = fn()
    monkeypatch.setenv("NPR_JIT", "1")
    b = fn()
    return a, b


def assert_same(a, b):
    assert type(a) is type(b)
    if isinstance(a, tuple):
        assert len(a) == len(b)
        for x, y in zip(a, b):
            assert_same(x, y)
    else:
        assert a.dtype == b.dtype and a.shape == b.shape
        np.testing.assert_array_equal(a, b)


def test_numba_is_there(monkeypatch):
    """make test installs numba: a missing or broken one must fail here, not pass as numpy."""
    monkeypatch.setenv("NPR_JIT", "1")
    assert jit.kernels("topology", 0) is not None
    assert jit.kernels("refine", 0) is not None


def test_modes(monkeypatch):
    monkeypatch.setenv("NPR_JIT", "0")
    assert jit.kernels("topology", 10 ** 9) is None
    monkeypatch.delenv("NPR_JIT")
    assert jit.kernels("topology", jit.MIN_FACES - 1) is None
    assert jit.kernels("topology", jit.MIN_FACES) is not None
    monkeypatch.setenv("NPR_JIT", "1")
    assert jit.kernels("no_such_kernels", 0) is None  # a module that does not load: numpy runs


def random_faces(rng, n_vertices, n_faces):
    """Faces with repeated edges in both directions, non-manifold fins and unused vertices."""
    f = rng.integers(0, n_vertices, size=(n_faces, 3))
    f = f[(f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])]
    return np.concatenate([f, f[: len(f) // 4, ::-1], f[: len(f) // 8]])


@pytest.mark.parametrize("seed", range(4))
def test_edge_table_random(monkeypatch, seed):
    rng = np.random.default_rng(seed)
    nv = int(rng.integers(3, 200))
    f = random_faces(rng, nv, int(rng.integers(1, 400)))
    nv += 5  # vertices no face uses
    a, b = both(monkeypatch, lambda: tuple(edge_table(f, nv)))
    assert_same(a, b)
    assert b[3].dtype == half_dtype(len(f))


def test_edge_table_empty_and_one(monkeypatch):
    for f in (np.zeros((0, 3), np.int64), np.array([[0, 1, 2]])):
        assert_same(*both(monkeypatch, lambda: tuple(edge_table(f, 3))))


@pytest.mark.parametrize("model", ["stanford-bunny.obj", "fandisk.obj", "teapot.obj", "wingnut.obj"])
def test_edge_table_models(monkeypatch, model):
    from nprcli import load
    mesh = load(MODELS / model)
    assert_same(*both(monkeypatch, lambda: tuple(edge_table(mesh.faces, len(mesh.vertices)))))


def bunny_view(tolerance_px, ortho=False):
    from nprcli import load
    mesh = load(MODELS / "stanford-bunny.obj")
    lo, hi = mesh.bounds
    c = 0.5 * (lo + hi)
    camera = Camera(eye=c + np.array([0.3, 0.1, 2.2]) * mesh.diagonal, target=c, up=(0, 1, 0), fov_deg=30,
                    width=800, height=800, ortho=ortho, ortho_height=0.6 * mesh.diagonal)
    creases = np.flatnonzero(mesh.edge_cos_dihedral < np.cos(np.radians(40)))
    return mesh, mesh.corner_normals(creases), creases, camera


@pytest.mark.parametrize("threads", [1, 2])
@pytest.mark.parametrize("tolerance", [0.05, 0.3])
def test_refinement_same_both_ways(monkeypatch, tolerance, threads):
    """Whole refinements: the same faces split, the same vertices, normals and creases (the
    errors found on one thread or two)."""
    monkeypatch.setattr(R, "PARALLEL_FACES", 50_000 if threads == 1 else 0)

    def run():
        mesh, cn, creases, camera = bunny_view(tolerance)
        r = R.refine_near_contours(mesh, cn, creases, camera, tolerance)
        return r.mesh.faces, r.mesh.vertices, np.asarray(r.corner_normals), r.crease_edges, r.levels, r.faces_split
    a, b = both(monkeypatch, run)
    assert a[4] >= 1 and a[5] > 0  # the test refines
    for x, y in zip(a[:4], b[:4]):
        assert_same(x, y)
    assert a[4:] == b[4:]


@pytest.mark.parametrize("ortho", [False, True])
def test_face_errors_close(monkeypatch, ortho):
    mesh, cn, _, camera = bunny_view(0.1, ortho)
    ids = np.arange(0, len(mesh.faces), 3)
    a, b = both(monkeypatch, lambda: R._face_errors(mesh, cn, camera, ids))
    assert a.shape == b.shape and np.isfinite(b).all()
    np.testing.assert_allclose(b, a, rtol=1e-12, atol=1e-15)
    assert (a > 0).mean() > 0.5


def test_masks_same(monkeypatch):
    mesh, cn, _, camera = bunny_view(0.1)
    rng = np.random.default_rng(3)
    mark = rng.random(len(mesh.faces)) < 0.01
    assert_same(*both(monkeypatch, lambda: R._edge_neighbours(mesh, mark)))
    assert_same(*both(monkeypatch, lambda: R._cut_edges(mesh, mark)))
    from nprcli.kernels import refine as K
    cut = R._cut_edges(mesh, mark)
    np.testing.assert_array_equal(K.cut_counts(mesh.face_edges, cut), cut[mesh.face_edges].sum(axis=1))
    vmask = rng.random(len(mesh.vertices)) < 0.02
    from nprcli.kernels import topology as T
    np.testing.assert_array_equal(T.faces_at_vertices(mesh.faces, vmask),
                                  np.flatnonzero(vmask[mesh.faces].any(axis=1)))


@pytest.mark.parametrize("threads", [1, 2])
@pytest.mark.parametrize("model", ["stanford-bunny.obj", "fandisk.obj", "truck.obj", "wingnut.obj"])
def test_assembled_mesh_same(monkeypatch, model, threads):
    """Loading a model (cleaning, edge table, areas, winding flips, dihedral angles) gives the
    same arrays both ways (the kernels on one thread, or on two however small the mesh)."""
    from nprcli import load
    from nprcli.kernels import topology as K
    if threads == 2:
        monkeypatch.setattr(K, "PARALLEL_FACES", 0)

    def run():
        m = load(MODELS / model)
        return (m.faces, m.vertices, m.edges, m.face_edges, m.edge_face_count, m.edge_halfedges, m.face_areas,
                m.edge_cos_dihedral, m._winding_flipped)
    assert_same(*both(monkeypatch, run))


def test_degenerate_and_flipped_faces_same(monkeypatch):
    """Zero-area faces, a flipped face, a fin of three faces: areas, flips and angles."""
    from nprcli.mesh.load import RawObject

    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0.5], [2, 0, 0], [0.5, 0.5, 1], [3, 0, 0]], float)
    f = np.array([[0, 1, 2], [2, 1, 3], [1, 4, 3], [1, 2, 5], [3, 1, 4], [0, 4, 6]])

    def run():
        m = Mesh.from_objects([RawObject("o", v.copy(), f.copy())])
        return m.faces, m.face_areas, m.edge_cos_dihedral, m._winding_flipped, m.edge_face_count
    assert_same(*both(monkeypatch, run))


@pytest.mark.parametrize("model", ["stanford-bunny.obj", "fandisk.obj", "truck.obj"])
@pytest.mark.parametrize("angle", [None, 30.0])
def test_corner_normals_same(monkeypatch, model, angle):
    """Area-weighted corner normals, one per vertex or split at creases: the same bits."""
    from nprcli import load

    def run():
        m = load(MODELS / model)
        split = None if angle is None else np.flatnonzero(m.edge_cos_dihedral < np.cos(np.radians(angle)))
        cn = m.corner_normals(split)
        return cn.table, cn.label, cn.vertex
    assert_same(*both(monkeypatch, run))


@pytest.mark.parametrize("ortho", [False, True])
def test_contour_faces_and_segments_same(monkeypatch, ortho):
    from nprcli.lines.features import contour_segments, corner_view_dot
    mesh, cn, _, camera = bunny_view(0.1, ortho)

    def run():
        mesh.view_memo.corner_view_dot = None
        d = corner_view_dot(mesh, cn, camera)
        seg = contour_segments(mesh, cn, camera)
        return d.changing(), d.values, seg.p, seg.normal, seg.face, seg.keys, seg.front
    a, b = both(monkeypatch, run)
    assert len(a[0]) > 100
    assert_same(a, b)


@pytest.mark.parametrize("model", ["stanford-bunny.obj", "fandisk.obj", "truck.obj"])
def test_chains_same(monkeypatch, model):
    """Chains of contours and edge features: open, closed, junctions; the same polylines."""
    from nprcli import load
    from nprcli.camera import orbit_camera
    from nprcli.lines.chains import chain_segments
    from nprcli.pipeline import Features, Pipeline
    mesh = load(MODELS / model)
    pipe = Pipeline(mesh, orbit_camera(mesh.vertices, 600, 600), Features(refine_tolerance=0))
    seg = pipe.segments

    def run():
        pl = chain_segments(seg)
        return pl.points, pl.normals, pl.offsets, pl.piece_seg, pl.closed, pl.kind
    a, b = both(monkeypatch, run)
    assert len(a[2]) > 3 and a[4].any() == b[4].any()
    assert_same(a, b)


@pytest.mark.parametrize("mode", ["0", "1"])
def test_stats_show_compiled_kernels(monkeypatch, tmp_path, mode):
    """--stats counts the compiled kernels a render used (none with NPR_JIT=0), and the
    drawing is the same either way."""
    import json

    from click.testing import CliRunner

    from nprcli.cli import main
    monkeypatch.setenv("NPR_JIT", mode)
    out, stats = tmp_path / f"b{mode}.svg", tmp_path / "s.json"
    r = CliRunner().invoke(main, ["render", str(MODELS / "stanford-bunny.obj"), "-o", str(out), "--stats", str(stats)])
    assert r.exit_code == 0, r.output
    counts = json.loads(stats.read_text())["counts"]
    compiled = {k for k in counts if k.startswith("compiled_")}
    assert (compiled >= {"compiled_topology", "compiled_clean"}) if mode == "1" else not compiled
    other = tmp_path / ("b0.svg" if mode == "1" else "b1.svg")
    monkeypatch.setenv("NPR_JIT", "0" if mode == "1" else "1")
    CliRunner().invoke(main, ["render", str(MODELS / "stanford-bunny.obj"), "-o", str(other)])
    assert out.read_bytes() == other.read_bytes()


@pytest.mark.parametrize("model", ["stanford-bunny.obj", "truck.obj"])
def test_edge_table_two_threads(monkeypatch, model):
    """The table made on two threads (vertex ranges) is the one-thread table."""
    from nprcli import load
    from nprcli.kernels import topology as K
    mesh = load(MODELS / model)
    one = K.edge_table(mesh.faces, len(mesh.vertices), np.int32)
    monkeypatch.setattr(K, "PARALLEL_FACES", 0)
    assert_same(one, K.edge_table(mesh.faces, len(mesh.vertices), np.int32))
    want = both(monkeypatch, lambda: tuple(edge_table(mesh.faces, len(mesh.vertices))))[0]
    assert_same(want, K.edge_table(mesh.faces, len(mesh.vertices), np.int32))


@pytest.mark.parametrize("seed", range(3))
def test_sweep_candidates_same(monkeypatch, seed):
    """The compiled sweep gives numpy's candidate pairs in numpy's order, across chunks."""
    from nprcli.visibility import sweep
    rng = np.random.default_rng(seed)
    n = 3000
    a = rng.random((n, 2)) * 500
    b = a + rng.normal(size=(n, 2)) * 20
    b[:50] = a[:50]                      # points
    a[50:100, 1] = b[50:100, 1] = 7.0    # one horizontal line
    monkeypatch.setattr(sweep, "CHUNK", 4096)

    def run():
        pairs = list(sweep.candidate_pairs(a, b, 1e-6))
        return np.concatenate([p[0] for p in pairs]), np.concatenate([p[1] for p in pairs])
    x, y = both(monkeypatch, run)
    assert len(x[0]) > 10_000
    assert_same(x, y)
    assert_same(*both(monkeypatch, lambda: sweep.find_intersections(a, b, 1e-6)))


def test_object_bounds_same(monkeypatch):
    """Per-object bounds from the face boxes (twelve spheres)."""
    from nprcli.lines import intersections as I
    from nprcli.mesh.load import RawObject
    from tests.support import icosphere
    rng = np.random.default_rng(2)
    objects = []
    for k in range(12):
        s = icosphere(2, radius=0.2 + rng.random(), centre=rng.normal(size=3))
        objects.append(RawObject(f"s{k}", np.asarray(s.vertices), np.asarray(s.faces, np.int64)))
    mesh = Mesh.from_objects(objects)

    def run():
        order, offsets, present, _ = I._object_faces(mesh)
        lo, hi = I._face_boxes(mesh, None)
        mesh.assembly = None   # not the bounds recorded while joining
        return I._object_bounds(mesh, order, offsets, present, lo, hi) + I._object_bounds(mesh, order, offsets,
                                                                                          present)
    a, b = both(monkeypatch, run)
    assert len(a[0]) > 10
    assert_same(a, b)


def test_check_arrays_flags_each_problem():
    from nprcli.kernels import clean as K
    from nprcli.mesh.load import MAX_COORD
    v = np.random.default_rng(1).normal(size=(50, 3))
    f = np.random.default_rng(2).integers(0, 50, size=(80, 3))
    assert K.check_arrays(v, f, MAX_COORD) == (True, True, True)
    for bad, want in ((np.nan, (False, True, True)), (np.inf, (False, True, True)),
                      (2 * MAX_COORD, (True, False, True))):
        w = v.copy()
        w[7, 1] = bad
        assert K.check_arrays(w, f, MAX_COORD) == want
    for index in (-1, 50):
        g = f.copy()
        g[3, 2] = index
        assert K.check_arrays(v, g, MAX_COORD) == (True, True, False)


def test_bad_big_model_names_the_problem(monkeypatch, tmp_path):
    """With the compiled check (NPR_JIT=1), a NaN still gets numpy's one-line message."""
    from nprcli import load
    from nprcli.errors import NprError
    monkeypatch.setenv("NPR_JIT", "1")
    p = tmp_path / "nan.obj"
    p.write_text("v 0 0 0\nv 1 0 nan\nv 0 1 0\nf 1 2 3\n")
    with pytest.raises(NprError, match="NaN or infinite"):
        load(p)


def test_find_copies_same(monkeypatch):
    """Translated copies among the objects of a mesh (spheres, some moved copies of others)."""
    from nprcli.lines import intersections as I
    from nprcli.mesh.load import RawObject
    from tests.support import icosphere
    rng = np.random.default_rng(4)
    objects = []
    for k in range(10):
        s = icosphere(1 + k % 2, radius=1.0, centre=(0, 0, 0))
        v = np.asarray(s.vertices) * (1.0 if k % 3 else 1.5)
        objects.append(RawObject(f"s{k}", v + rng.normal(size=3) * 5, np.asarray(s.faces, np.int64)))
    mesh = Mesh.from_objects(objects)
    mesh.assembly = None   # found here, not taken from the join

    def run():
        order, offsets, present, grouped = I._object_faces(mesh)
        return np.array(I._find_copies(mesh, order, offsets, present, None))
    a, b = both(monkeypatch, run)
    assert (a != np.arange(len(a))).sum() >= 4   # copies found
    assert_same(a, b)


@pytest.mark.parametrize("model", ["stanford-bunny.obj", "fandisk.obj", "truck.obj"])
def test_normal_smoothing_kernel_matches_numpy(monkeypatch, model):
    """Curvature's normal smoothing, compiled (big meshes) and in numpy: the same bits, on a
    scan, a CAD part with crease-split normals and an open non-manifold model."""
    from nprcli.mesh.curvature import LINE_SMOOTH, _smooth_corner_normals, smoothing_iterations, vertex_curvatures
    from nprcli.mesh.load import load_objects
    monkeypatch.setenv("NPR_JIT", "1")
    assert jit.kernels("curvature", 0) is not None
    mesh = Mesh.from_objects(load_objects(MODELS / model))
    cn = mesh.corner_normals(mesh.crease_edges(30.0))
    rounds = max(3, smoothing_iterations(mesh, LINE_SMOOTH))
    a, b = both(monkeypatch, lambda: _smooth_corner_normals(mesh, cn, rounds))
    assert_same(a, b)
    a, b = both(monkeypatch, lambda: vertex_curvatures(mesh, cn, smooth=LINE_SMOOTH).dcurv)
    assert_same(a, b)
