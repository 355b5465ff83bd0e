"""Edge tables: the one-sort table equals a plain stable-argsort construction, and a refined
mesh's table carried over from its parent's (remade only around the split faces) equals the
table made from scratch, array for array, level after level, on clean, open and non-manifold
meshes."""

import numpy as np
import pytest

from nprcli.camera import orbit_camera
from nprcli.mesh import mesh as mesh_module, topology
from nprcli.mesh.load import load_objects
from nprcli.mesh.mesh import Mesh
from nprcli.mesh.refine import refine_near_contours
from nprcli.mesh.shapes import as_mesh
from nprcli.pipeline import Features, Pipeline
from tests.oracle.solids import build_solids
from tests.support import MODELS


def plain_table(faces: np.ndarray, nv: int):
    """The edge table the obvious way: a stable argsort of the half-edge keys."""
    a, b = faces.reshape(-1), np.roll(faces, -1, axis=1).reshape(-1)
    key = np.minimum(a, b) * (nv + 1) + np.maximum(a, b)
    order = np.argsort(key, kind="stable")
    sk = key[order]
    first = np.concatenate([[True], sk[1:] != sk[:-1]]) if len(sk) else np.zeros(0, bool)
    start = np.flatnonzero(first)
    counts = np.diff(np.append(start, len(sk)))
    inverse = np.empty(len(key), np.int64)
    inverse[order] = np.cumsum(first) - 1
    h0 = order[start]
    h1 = np.where(counts >= 2, order[np.minimum(start + 1, max(len(sk) - 1, 0))], -1)
    return (np.stack([sk[start] // (nv + 1), sk[start] % (nv + 1)], axis=1).reshape(-1, 2),
            inverse.reshape(-1, 3), counts, np.stack([h0, h1], axis=1).reshape(-1, 2))


def assert_same(got, want, what=""):
    """Equal values; vertex and edge ids int64 (callers make int64 keys from them), counts and
    half-edges int32."""
    for name, g, w, dtype in zip(("edges", "face_edges", "counts", "halves"), got, want,
                                 (np.int64, np.int64, np.int32, np.int32)):
        assert g.dtype == dtype and g.shape == w.shape and np.array_equal(g, w), (what, name)


def random_faces(rng, nv, nf):
    """Faces on few vertices: repeated edges (non-manifold), open edges, repeated vertices."""
    return rng.integers(0, nv, size=(nf, 3)).astype(np.int64)


@pytest.mark.parametrize("bits", [64, 20, 12])
def test_one_sort_table_matches_a_stable_argsort(monkeypatch, bits):
    """Also with the key too wide for one sort (SORT_BITS lowered): sorted in parts."""
    monkeypatch.setattr(topology, "SORT_BITS", bits)
    rng = np.random.default_rng(bits)
    for nv, nf in [(1, 0), (3, 1), (5, 40), (40, 300), (300, 200)]:
        f = random_faces(rng, nv, nf)
        assert_same(topology.edge_table(f, nv), plain_table(f, nv), (nv, nf))


def test_stable_order_is_argsort():
    rng = np.random.default_rng(3)
    keys = rng.integers(0, 50, 10_000)
    order, sk = topology.stable_order(keys, 49)
    assert np.array_equal(order, np.argsort(keys, kind="stable")) and np.array_equal(sk, np.sort(keys))


@pytest.mark.parametrize("jit", ["0", "1"])
@pytest.mark.parametrize("blocks", [2048, 0])
def test_splice_is_delete_then_insert(monkeypatch, blocks, jit):
    """Block copies (few changes) and masks or the compiled row runs (many) give the rows
    np.delete and np.insert give, for rows of any width and dtype."""
    monkeypatch.setenv("NPR_JIT", jit)
    monkeypatch.setattr(topology, "BLOCKS", blocks)
    if blocks == 0:   # masks always, whatever the size
        monkeypatch.setattr(topology, "BLOCK_BYTES", 1 << 62)
    rng = np.random.default_rng(5)
    for _ in range(500):
        src = rng.integers(0, 99, (int(rng.integers(0, 40)), 2))
        drop = np.flatnonzero(rng.random(len(src)) < rng.random())
        rest = np.delete(src, drop, axis=0)
        k = int(rng.integers(0, 6))
        at = np.sort(rng.choice(len(rest) + k, size=k, replace=False))
        rows = rng.integers(100, 199, (k, 2))
        want = rest
        for pos, row in zip(at, rows):   # ascending positions in the result
            want = np.insert(want, pos, row, axis=0)
        assert np.array_equal(topology.splice(src, drop, at, rows), want)
        for dt in (np.float64, np.int32, bool):   # 1D and other widths too
            s1, w1 = src[:, 0].astype(dt), want[:, 0].astype(dt)
            got = topology.splice(s1, drop, at, rows[:, 0].astype(dt))
            assert got.dtype == w1.dtype and np.array_equal(got, w1)


@pytest.fixture(params=["numpy", "compiled"])
def jit_mode(request, monkeypatch):
    """The numpy code and the compiled kernels (nprcli/kernels/topology)."""
    monkeypatch.setenv("NPR_JIT", "0" if request.param == "numpy" else "1")


def test_carried_table_matches_a_rebuild_for_any_kept_faces(jit_mode):
    """Random kept faces and random new faces on old and new vertices."""
    rng = np.random.default_rng(7)
    for trial in range(300):
        nv = int(rng.integers(1, 50))
        f = random_faces(rng, nv, int(rng.integers(0, 150)))
        keep = rng.random(len(f)) < rng.choice([0.0, 0.5, 0.95, 1.0])
        nv2 = nv + int(rng.integers(0, 8))
        faces = np.concatenate([f[keep], random_faces(rng, nv2, int(rng.integers(0, 20)))])
        table, carried = topology.refined_edge_table(topology.edge_table(f, nv), f, keep, faces, nv2)
        want = plain_table(faces, nv2)
        assert_same(table, want, trial)
        gone = carried.edge_map < 0
        parent_edges = topology.edge_table(f, nv).edges
        assert np.array_equal(table.edges[carried.edge_map[~gone]], parent_edges[~gone])
        assert not np.isin(parent_edges[gone] @ [nv2 + 1, 1], want[0] @ [nv2 + 1, 1]).any()


def _cube():
    v, f = build_solids()["cube"].merged()
    return as_mesh((v, f))


MESHES = {
    "bunny": lambda: Mesh.from_objects(load_objects(MODELS / "stanford-bunny.obj")),
    "cube": _cube,
    "truck": lambda: Mesh.from_objects(load_objects(MODELS / "truck.obj")),      # open, non-manifold, 50 parts
    "suzanne": lambda: Mesh.from_objects(load_objects(MODELS / "suzanne.obj")),  # open, a non-manifold edge
}
TOPOLOGY = ("edges", "face_edges", "edge_face_count", "edge_halfedges", "edge_faces", "_winding_flipped",
            "boundary_edges", "nonmanifold_edges", "face_areas", "bounds", "edge_cos_dihedral", "face_normals")


@pytest.mark.parametrize("carry", [True, False], ids=["carried", "rebuilt"])
@pytest.mark.parametrize("name", list(MESHES))
def test_refined_topology_equals_a_rebuild(name, carry, jit_mode, monkeypatch):
    """Carried over (what a big mesh with few split faces gets) or made again (the rest), a
    refinement's topology is the rebuilt mesh's."""
    monkeypatch.setattr(mesh_module, "CARRY_TABLE_FACES", 0 if carry else 10 ** 12)
    monkeypatch.setattr(mesh_module, "CARRY_TABLE_CHANGED", 1.0)
    mesh = MESHES[name]()
    cam = orbit_camera(mesh.vertices, 800, 800, view=(30.0, 20.0))
    tol = 0.02 if name == "cube" else 0.05
    pipe = Pipeline(mesh, cam, Features(refine_tolerance=tol))
    cn, creases = pipe.corner_normals, pipe.normal_splits
    if name == "cube":   # flat faces never bulge: smooth normals make every face a contour face
        cn, creases = mesh.corner_normals(), np.zeros(0, np.int64)
    split_before = 0
    for levels in (1, 2, 3):
        r = refine_near_contours(mesh, cn, creases, cam, tol, max_levels=levels)
        assert r.levels == levels and r.faces_split > split_before, (name, levels)
        split_before = r.faces_split
        got = r.mesh
        carried = {"_edge_table", "_winding_flipped"} if carry else set()
        assert carried | {"face_areas", "bounds"} <= set(got.__dict__)
        fresh = Mesh(got.vertices, got.faces, got.face_object, got.object_names)
        for attr in TOPOLOGY:
            a, b = getattr(got, attr), getattr(fresh, attr)
            assert a.dtype == b.dtype and np.array_equal(a, b), (name, levels, attr)
        # the creases found by key are the rebuilt mesh's edges with the same vertex pairs
        keys = r.mesh.edges @ [len(got.vertices) + 1, 1]
        assert np.all(np.diff(keys) > 0)
        assert len(r.crease_edges) == len(np.unique(r.crease_edges))
