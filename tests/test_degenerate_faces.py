"""Near-degenerate faces (needles, collinear slivers, point-like faces) are removed before the
topology is built, and the faces around them stay joined: needles collapse, T-junctions that a
sliver filled are split. Clean models lose no face."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner
from scipy.spatial import cKDTree

from nprcli.cli.app import main
from nprcli.mesh import mesh as mesh_mod
from nprcli.mesh.load import RawObject, load_objects
from nprcli.mesh.mesh import Mesh
from nprcli.mesh.shapes import icosphere
from tests.support import MODELS, write_obj

BUNNY = MODELS / "stanford-bunny.obj"
TRANSFORMS = [(1.0, 0.0), (1e-3, 0.0), (1e5, 0.0), (1.0, 1e-3), (1.0, 1e5)]  # (scale, shift)
TOPOLOGY = ("near_degenerate_dropped", "sliver_vertices_merged", "t_junctions_split", "duplicate_faces_dropped")


# ---------------------------------------------------------------- helpers ---

def cli(*args) -> str:
    """stdout of ``npr ARGS`` run in-process."""
    res = CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False)
    assert res.exit_code == 0, res.output
    return res.output


def info(path) -> dict:
    return json.loads(cli("info", path, "--json"))


def visible_points(path, tmp_path, step=0.25) -> np.ndarray:
    """(N, 2) pixel points every ``step`` px along the visible (qi 0) strokes of a default render."""
    out = tmp_path / f"{path.stem}.json"
    cli("render", path, "-o", out)
    pts = []
    for s in json.loads(out.read_text())["strokes"]:
        if s["qi"] != 0:
            continue
        p = np.asarray(s["points"], float)
        for a, b in zip(p[:-1], p[1:]):
            n = max(1, int(np.ceil(np.linalg.norm(b - a) / step)))
            pts.append(a + np.linspace(0.0, 1.0, n, endpoint=False)[:, None] * (b - a))
        pts.append(p[-1:])
    return np.concatenate(pts)


def hausdorff(a: np.ndarray, b: np.ndarray) -> float:
    return float(max(cKDTree(b).query(a)[0].max(), cKDTree(a).query(b)[0].max()))


def clean(v, f, scale=1.0, shift=0.0) -> Mesh:
    return Mesh.from_objects([RawObject("m", np.asarray(v, float) * scale + shift, np.asarray(f))])


def signed_volume(m: Mesh) -> float:
    t = m.vertices[m.faces]
    return float(np.einsum("ij,ij->i", t[:, 0], np.cross(t[:, 1], t[:, 2])).sum() / 6.0)


def same_faces(a: np.ndarray, b: np.ndarray) -> bool:
    """Same oriented triangles, whatever the order of the faces and the first corner."""
    def canon(f):
        f = np.asarray(f)
        f = np.stack([np.roll(f, -k, axis=1) for k in range(3)], axis=1)[np.arange(len(f)), f.argmin(1)]
        return f[np.lexsort(f.T[::-1])]
    return np.array_equal(canon(a), canon(b))


def assert_closed(m: Mesh):
    assert len(m.boundary_edges) == 0 and len(m.nonmanifold_edges) == 0
    assert m.report.faces_reoriented == 0


def cube():
    v = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
    f = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                  [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    return v, f


# ------------------------------------------------- the bunny with slivers ---

def dirty_bunny(path, seed=0):
    """The bunny plus 200 zero-area slivers on existing edges (a, b) and a new vertex on the line
    through them (half at the midpoint, others anywhere from t = -1 to 2, a few within 1e-6 of
    an end: needles) and 50 duplicate faces (corners rotated)."""
    o = load_objects(BUNNY)[0]
    v, f = o.vertices, o.faces
    rng = np.random.default_rng(seed)
    picks = rng.choice(len(f), 200, replace=False)
    k = rng.integers(0, 3, 200)
    a, b = f[picks, k], f[picks, (k + 1) % 3]
    t = np.where(rng.random(200) < 0.5, 0.5, rng.uniform(-1.0, 2.0, 200))
    t[:10] = [1e-6, 1 - 1e-6, 1 + 1e-6, -1e-6] * 2 + [0.25, 0.75]
    new = v[a] + t[:, None] * (v[b] - v[a])
    slivers = np.stack([a, len(v) + np.arange(200), b], axis=1)
    turn = rng.random(200) < 0.5
    slivers[turn] = slivers[turn][:, ::-1]
    dup = np.roll(f[rng.choice(len(f), 50, replace=False)], 1, axis=1)
    return write_obj(path, [("bunny", np.concatenate([v, new]), np.concatenate([f, slivers, dup]))])


@pytest.fixture(scope="module")
def bunnies(tmp_path_factory):
    if not BUNNY.exists():
        pytest.skip(f"{BUNNY} not found")
    return BUNNY, dirty_bunny(tmp_path_factory.mktemp("bunny") / "dirty-bunny.obj")


def test_bunny_slivers_info(bunnies):
    """npr info: the same topology as the clean bunny (no new non-manifold or boundary edges),
    all 200 slivers counted as near-degenerate and dropped, the 50 duplicates as duplicates."""
    ref, got = (info(p) for p in bunnies)
    for key in ("faces", "vertices", "components", "boundary_edges", "nonmanifold_edges", "bounding_box"):
        assert got[key] == ref[key], key
    assert got["near_degenerate_faces_dropped"] == 200 and got["duplicate_faces_dropped"] == 50
    assert got["t_junctions_split"] == 0 and got["zero_area_faces"] == 0
    assert ref["near_degenerate_faces_dropped"] == ref["sliver_vertices_merged"] == 0


def test_bunny_slivers_render(bunnies, tmp_path):
    """A default render draws the clean bunny's visible lines (symmetric Hausdorff < 0.5 px
    between densely sampled visible strokes; before: ~170 px, short lines all over the body)."""
    ref, got = (visible_points(p, tmp_path) for p in bunnies)
    assert hausdorff(ref, got) < 0.5


# ----------------------------------------------------------- small cases ---

def quad_with_needle(eps=1e-7):
    """A unit square (0, 1, 2), (0, 2, 3) whose second triangle uses vertex 4, ``eps`` from
    corner 2, and the needle (0, 2, 4) closing the crack between them."""
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [1 + eps, 1 + 0.5 * eps, 0]], float)
    return v, np.array([[0, 1, 2], [0, 4, 3], [0, 2, 4]])


@pytest.mark.parametrize("scale,shift", TRANSFORMS)
def test_quad_with_needle(scale, shift):
    v, f = quad_with_needle()
    m = clean(v, f, scale, shift)
    assert same_faces(m.faces, [[0, 1, 2], [0, 2, 3]]) and len(m.vertices) == 4
    assert len(m.boundary_edges) == 4 and len(m.nonmanifold_edges) == 0
    r = m.report
    assert (r.near_degenerate_dropped, r.sliver_vertices_merged, r.t_junctions_split) == (1, 1, 0)


@pytest.mark.parametrize("scale,shift", TRANSFORMS)
def test_needle_collapsing_an_edge(scale, shift):
    """A sphere vertex moved to 1e-7 of a neighbour: the two faces on that edge are needles; the
    edge collapses (the vertex merges into its neighbour) and the sphere stays closed."""
    v, f = icosphere(2)
    u, w = f[0, 0], f[0, 1]
    v = v.copy()
    v[w] = v[u] + 1e-7 * (v[w] - v[u])
    m = clean(v, f, scale, shift)
    assert len(m.faces) == len(f) - 2 and len(m.vertices) == len(v) - 1
    assert_closed(m)
    assert (m.report.near_degenerate_dropped, m.report.sliver_vertices_merged) == (2, 1)


def cube_with_t_junction(steps):
    """The cube with face (0, 1, 3) cut at ``steps`` points of its edge 0-1 (new vertices 8...)
    and the crack to face (0, 5, 1) across that edge filled with collinear slivers."""
    v, f = cube()
    mids = [8 + i for i in range(len(steps))]
    v = np.vstack([v, [[0, 0, s] for s in steps]])
    chain = [0, *mids, 1]
    fan = [[p, q, 3] for p, q in zip(chain[:-1], chain[1:])]
    slivers = [[0, 1, mids[0]]] + [[p, 1, q] for p, q in zip(mids[:-1], mids[1:])]
    return v, np.vstack([f[1:], fan, slivers]), len(slivers)


@pytest.mark.parametrize("steps", [[0.5], [0.3], [1 / 3, 2 / 3], [0.2, 0.5, 0.9]], ids=str)
@pytest.mark.parametrize("scale,shift", TRANSFORMS)
def test_cube_t_junction_split(steps, scale, shift):
    """The slivers go and the face across the edge is split at each T vertex: a closed,
    consistently wound cube of volume 1 again (dropping the slivers alone leaves a crack)."""
    v, f, n = cube_with_t_junction(steps)
    m = clean(v, f, scale, shift)
    assert_closed(m)
    assert (m.report.near_degenerate_dropped, m.report.t_junctions_split) == (n, n)
    assert len(m.faces) == len(f)
    assert abs(signed_volume(m) - scale ** 3) < 1e-9 * scale ** 3


def test_cube_appended_sliver():
    """A sliver on a cube edge and a new vertex (its midpoint, or beyond an end on the same line):
    dropping it is enough; the new vertex goes with it."""
    v, f = cube()
    for t in (0.5, 1.7, -0.4):
        vv = np.vstack([v, [[0, 0, t]]])
        m = clean(vv, np.vstack([f, [[0, 8, 1]]]))
        assert same_faces(m.faces, f) and np.array_equal(m.vertices, v)
        assert m.report.near_degenerate_dropped == 1 and m.report.t_junctions_split == 0


def test_cube_t_junction_render(tmp_path):
    """The repaired cube draws the clean cube's visible lines."""
    v, f = cube()
    tv, tf, _ = cube_with_t_junction([0.3, 0.6])
    ref = visible_points(write_obj(tmp_path / "cube.obj", [("c", v, f)]), tmp_path)
    got = visible_points(write_obj(tmp_path / "tcube.obj", [("c", tv, tf)]), tmp_path)
    assert hausdorff(ref, got) < 0.5


def split_vertex(offset):
    """icosphere(1) with vertex 0 replaced by three copies ``offset`` (relative to the diagonal)
    apart, each used by a third of its faces; three needles and one point-like face (all three
    corners within ``offset``) close the gaps."""
    v, f = icosphere(1)
    around = [tuple(np.roll(r, -list(r).index(0))) for r in f if 0 in r]      # (0, x, y) each
    ring = [around[0][1]]
    while len(ring) < len(around):                                            # x0, x1, ... in order
        ring.append(next(y for _, x, y in around if x == ring[-1]))
    n, diag = len(v), 2.0 * np.sqrt(3.0)
    copies = [0, n, n + 1]
    v = np.vstack([v, v[[0, 0]]])
    v[copies] += offset * diag * np.array([[1, 0, 0], [-0.5, 0.8, 0], [-0.5, -0.8, 0.3]])
    sector = [copies[3 * i // len(ring)] for i in range(len(ring))]
    faces = [r for r in f if 0 not in r]
    faces += [[sector[i], ring[i], ring[(i + 1) % len(ring)]] for i in range(len(ring))]
    faces += [[sector[i - 1], ring[i], sector[i]] for i in range(len(ring)) if sector[i] != sector[i - 1]]
    faces += [copies]
    return v, np.array(faces), f


@pytest.mark.parametrize("offset", [0.6e-9, 1e-9, 3e-9])
def test_point_like_face(offset):
    """Whether the weld grid merges some copies or not, the sphere comes back whole: every copy
    merged into vertex 0, the original faces, closed."""
    v, f, original = split_vertex(offset)
    m = clean(v, f)
    assert same_faces(m.faces, original) and len(m.vertices) == len(v) - 2
    assert_closed(m)


@pytest.mark.parametrize("case", ["needle", "collapse", "t", "t3", "point"])
def test_scale_invariance(case):
    """The same faces and counts at 1e-3 and 1e5 scales and shifts."""
    v, f = {"needle": quad_with_needle, "collapse": lambda: (icosphere(2)[0], icosphere(2)[1]),
            "t": lambda: cube_with_t_junction([0.4])[:2], "t3": lambda: cube_with_t_junction([0.2, 0.5, 0.9])[:2],
            "point": lambda: split_vertex(3e-9)[:2]}[case]()
    if case == "collapse":
        v = v.copy()
        v[f[0, 1]] = v[f[0, 0]] + 1e-7 * (v[f[0, 1]] - v[f[0, 0]])
    results = [clean(v, f, s, t) for s, t in TRANSFORMS]
    for m in results[1:]:
        assert np.array_equal(m.faces, results[0].faces)
        assert all(getattr(m.report, k) == getattr(results[0].report, k) for k in TOPOLOGY)


def test_copies_share_the_repair(monkeypatch):
    """Translated copies of a mesh with slivers are recognised as copies, and come out as if each
    were cleaned on its own; a copy squashed to 1e-6 thickness has slivers the original has not
    and is cleaned on its own (here: collapses to a sheet)."""
    v, f, _ = cube_with_t_junction([0.5])
    flat = v * [1, 1, 1e-6]
    objs = [RawObject("a", v, f), RawObject("b", v + 5.0, f), RawObject("c", flat, f)]
    fast = Mesh.from_objects(objs)
    assert fast.assembly.copy_of[:2] == [0, 0] and fast.assembly.copy_of[2] == 2
    monkeypatch.setattr(mesh_mod, "_repeats", lambda objects: list(range(len(objects))))
    slow = Mesh.from_objects(objs)
    for name in ("vertices", "faces", "face_object", "edges", "edge_halfedges", "face_areas"):
        assert np.array_equal(getattr(fast, name), getattr(slow, name)), name
    assert fast.report == slow.report
    assert (fast.face_object == 2).sum() < len(f)


def test_thin_faces_above_the_ratio_stay():
    """A box 1e-3 thin (side faces 2 * area / longest**2 ~ 1e-3) is left alone."""
    v, f = cube()
    m = clean(v * [1, 1, 1e-3], f)
    assert len(m.faces) == 12 and m.report.near_degenerate_dropped == 0
    assert_closed(m)


def test_every_face_near_degenerate(tmp_path):
    """Only slivers: nothing left, info still answers, render gives the usual error line."""
    path = write_obj(tmp_path / "lines.obj", [("l", [[0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 1e-9, 0]],
                                               [[0, 1, 2], [1, 2, 3]])])
    doc = info(path)
    assert (doc["faces"], doc["vertices"], doc["near_degenerate_faces_dropped"]) == (0, 0, 2)
    res = CliRunner().invoke(main, ["render", str(path), "-o", str(tmp_path / "l.json")])
    assert res.exit_code != 0 and "no usable faces" in res.output and "2 near-degenerate" in res.output


# ------------------------------------------------------ clean models stay ---

MODEL_FILES = sorted(MODELS.glob("*.obj")) + sorted(MODELS.glob("*.off")) if MODELS.is_dir() else []


@pytest.mark.skipif(not MODEL_FILES, reason=f"{MODELS} not found")
@pytest.mark.parametrize("path", MODEL_FILES, ids=lambda p: p.name)
def test_clean_models_lose_no_face(path):
    r = Mesh.from_objects(load_objects(path)).report
    assert (r.near_degenerate_dropped, r.sliver_vertices_merged, r.t_junctions_split) == (0, 0, 0)
