"""The intersection search against a brute-force reference: every pair of faces, an exact
triangle-triangle test written here on its own (no broad phase, no grid), on small scenes
made to trip a broad phase: very different face sizes side by side, a big box through a
dense mesh, one object passing through itself, coplanar and touching faces, faces sharing
vertices, a soup of triangles over three decades of size."""

import numpy as np
import pytest

from nprcli.lines.intersections import intersection_segments
from nprcli.mesh.load import RawObject, load_objects
from nprcli.mesh.mesh import Mesh
from nprcli.mesh.shapes import cylinder, icosphere, torus
from tests.support import MODELS

PAIRS_AT_ONCE = 1 << 20


def _pair_segments(V, F, i, j):
    """Segments of face pairs (i, j): (K, 2, 3) ends and the (K,) pair rows that have one.

    Each triangle is cut by the other's plane where its corners' sides change, a corner on
    the plane counting as the positive side (the contour sign rule); the two cuts are
    intervals on the planes' common line, and their overlap, when longer than nothing, is
    the segment."""
    P, Q = V[F[i]], V[F[j]]                              # (K, 3, 3)
    nP = np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0])
    nQ = np.cross(Q[:, 1] - Q[:, 0], Q[:, 2] - Q[:, 0])
    dQ = np.einsum("kcx,kx->kc", Q - P[:, :1], nP)       # Q's corners against P's plane
    dP = np.einsum("kcx,kx->kc", P - Q[:, :1], nQ)
    sP, sQ = dP >= 0, dQ >= 0
    cuts = (sP.any(1) & ~sP.all(1)) & (sQ.any(1) & ~sQ.all(1))
    cuts &= (np.abs(nP).max(1) > 0) & (np.abs(nQ).max(1) > 0)
    rows = np.flatnonzero(cuts)
    line = np.cross(nP[rows], nQ[rows])
    ends = []
    for T, d, s in ((P[rows], dP[rows], sP[rows]), (Q[rows], dQ[rows], sQ[rows])):
        pts = []
        for k in range(3):                                # edge k -> k + 1
            m = (k + 1) % 3
            t = d[:, k] / np.where(s[:, k] != s[:, m], d[:, k] - d[:, m], 1.0)
            pts.append((s[:, k] != s[:, m], T[:, k] + t[:, None] * (T[:, m] - T[:, k])))
        # the two crossed edges, in edge order
        first = np.where(pts[0][0][:, None], pts[0][1], pts[1][1])
        second = np.where(pts[2][0][:, None], pts[2][1], pts[1][1])
        a, b = np.einsum("kx,kx->k", first, line), np.einsum("kx,kx->k", second, line)
        swap = a > b
        lo_p = np.where(swap[:, None], second, first)
        hi_p = np.where(swap[:, None], first, second)
        ends.append((np.minimum(a, b), np.maximum(a, b), lo_p, hi_p))
    (a0, a1, pa0, pa1), (b0, b1, pb0, pb1) = ends
    t0, t1 = np.maximum(a0, b0), np.minimum(a1, b1)
    p0 = np.where((a0 >= b0)[:, None], pa0, pb0)
    p1 = np.where((a1 <= b1)[:, None], pa1, pb1)
    ok = t1 > t0
    return np.stack([p0, p1], axis=1)[ok], rows[ok]


def _all_pairs(mesh: Mesh, within_objects: bool):
    """Every pair (i < j) of faces of two objects, and of one object when asked, in chunks."""
    obj = mesh.face_object
    faces_of = [np.flatnonzero(obj == k) for k in range(len(mesh.object_names))]
    for a, fa in enumerate(faces_of):
        for b in range(a, len(faces_of)):
            fb = faces_of[b]
            if a == b and not within_objects:
                continue
            step = max(1, PAIRS_AT_ONCE // max(1, len(fb)))
            for s in range(0, len(fa), step):
                i, j = np.meshgrid(fa[s:s + step], fb, indexing="ij")
                i, j = i.ravel(), j.ravel()
                keep = i < j if a == b else np.ones(len(i), bool)
                yield np.minimum(i, j)[keep], np.maximum(i, j)[keep]


def reference(mesh: Mesh, within_objects: bool):
    """{(fa, fb): (2, 3) segment} for every pair fa < fb that intersects: faces of two objects,
    and of one object when ``within_objects``, never two faces with a vertex in common."""
    V, F = mesh.vertices, mesh.faces
    out = {}
    for i, j in _all_pairs(mesh, within_objects):
        shared = (F[i][:, :, None] == F[j][:, None, :]).any(axis=(1, 2))
        i, j = i[~shared], j[~shared]
        seg, rows = _pair_segments(V, F, i, j)
        out.update({(int(a), int(b)): p for a, b, p in zip(i[rows], j[rows], seg)})
    return out


def assert_same_segments(mesh: Mesh, within_objects: bool, at_least: int = 1):
    """The search finds the reference's segments, the same count and ends within 1e-9 of the
    scene's diagonal; the reference has no more, but for pieces the search drops on purpose:
    those shorter than its 1e-9 snapping grid, and repeats of a segment another pair found."""
    seg, pairs = intersection_segments(mesh, within_objects=within_objects)
    ref = reference(mesh, within_objects)
    tol = 1e-9 * mesh.diagonal
    assert len(seg) >= at_least
    found = {}
    for (a, b), p in zip(pairs.tolist(), seg.p):
        key = (min(a, b), max(a, b))
        assert key in ref, f"pair {key} is not in the reference"
        r = ref[key]
        d = min(np.abs(p - r).max(), np.abs(p - r[::-1]).max())
        assert d <= tol, f"pair {key}: ends differ by {d}"
        found[key] = p
    assert len(found) == len(seg)           # no pair twice
    drawn = np.array([np.sort(np.round(p / tol).astype(np.int64).ravel()) for p in found.values()]).reshape(-1, 6)
    for key in set(ref) - set(found):       # left out: a point, or a segment drawn from another pair
        r = ref[key]
        if np.abs(r[0] - r[1]).max() <= 2 * tol:
            continue
        q = np.sort(np.round(r / tol).astype(np.int64).ravel())
        assert np.abs(drawn - q).max(axis=1).min() <= 4, f"pair {key} of the reference was not found"
    return seg


def _moved(vf, rot=None, shift=(0.0, 0.0, 0.0), scale=1.0):
    v, f = vf
    r = np.eye(3) if rot is None else rot
    return scale * v @ r.T + np.asarray(shift, float), f


def _rotation(seed: int) -> np.ndarray:
    q, r = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    return q * np.sign(np.diag(r))


def _box(size, centre=(0.0, 0.0, 0.0)):
    s = np.asarray(size, float) / 2
    v = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float) * s + np.asarray(centre)
    f = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                  [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    return v, f


def _objects(*parts):
    return Mesh.from_objects([RawObject(f"o{k}", np.asarray(v, float), np.asarray(f, np.int64))
                              for k, (v, f) in enumerate(parts)])


def test_spheres_of_very_different_face_sizes():
    mesh = _objects(icosphere(1, 1.0), icosphere(3, 0.6, (0.9, 0.25, 0.1)))
    for within in (False, True):
        assert_same_segments(mesh, within, at_least=50)


def test_big_box_through_a_dense_mesh():
    path = MODELS / "stanford-bunny.obj"
    if not path.exists():
        pytest.skip("no bunny model")
    bunny = load_objects(path)[0]
    lo, hi = bunny.vertices.min(0), bunny.vertices.max(0)
    box = _moved(_box(hi - lo), _rotation(5), 0.5 * (lo + hi) + 0.3 * (hi - lo))
    mesh = _objects((bunny.vertices, bunny.faces), box)
    assert_same_segments(mesh, False, at_least=100)


def test_big_box_through_a_sphere_one_object_within():
    box = _moved(_box((1.6, 0.3, 1.2)), _rotation(2), (0.2, 0.1, 0.0))
    v, f = icosphere(3, 0.7)
    mesh = Mesh.from_objects([RawObject("one", np.vstack([v, box[0]]), np.vstack([f, box[1] + len(v)]))])
    assert_same_segments(mesh, True, at_least=20)


def test_mesh_through_its_own_rotated_copy_merged_into_one_object():
    v, f = torus(1.0, 0.3, 40, 14)
    w, _ = _moved((v, f), _rotation(3), (0.15, 0.05, 0.0))
    mesh = Mesh.from_objects([RawObject("one", np.vstack([v, w]), np.vstack([f, f + len(v)]))])
    assert_same_segments(mesh, True, at_least=100)
    # between objects only: the same torus pair as two objects
    mesh2 = _objects((v, f), (w, f))
    a = assert_same_segments(mesh2, False, at_least=100)
    assert len(a) == len(intersection_segments(mesh, within_objects=True)[0])


def test_coplanar_and_touching_faces():
    a = _box((1.0, 1.0, 1.0))
    b = _box((1.0, 1.0, 1.0), (0.0, 0.0, 1.0))          # on top of a: a face in a's plane
    c = _box((0.6, 0.6, 1.0), (0.5, 0.3, 0.5))          # through both, sides coplanar with theirs
    d = _box((0.4, 2.0, 0.4), (0.0, 0.5, 0.5))          # touching a and b along a plane
    mesh = _objects(a, b, c, d)
    for within in (False, True):
        assert_same_segments(mesh, within, at_least=1)


def test_faces_sharing_vertices_are_not_paired():
    """A fan folded back through itself: neighbours share its centre and are never tested;
    a far face of the same object crossing the fan is."""
    ang = np.linspace(0, 2 * np.pi, 9)[:-1]
    rim = np.c_[np.cos(ang), np.sin(ang), 0.6 * np.sin(3 * ang)]
    v = np.vstack([[0, 0, 0], rim, [[0.3, -0.6, -0.5], [0.3, 0.6, -0.5], [0.35, 0.0, 0.9]]])
    fan = np.array([[0, 1 + k, 1 + (k + 3) % 8] for k in range(8)])   # overlapping, all share vertex 0
    far = np.array([[9, 10, 11]])
    mesh = Mesh.from_objects([RawObject("one", v, np.vstack([fan, far]))])
    seg = assert_same_segments(mesh, True, at_least=1)
    assert np.all(np.isin(seg.face, [len(fan)]) | np.isin(seg.face2, [len(fan)]))


def test_assembly_of_mixed_sizes():
    """Small dense spheres, a big box and a long thin cylinder through several of them."""
    rng = np.random.default_rng(11)
    parts = [icosphere(2, rng.uniform(0.1, 0.25), rng.uniform(-1, 1, 3)) for _ in range(9)]
    parts.append(_moved(_box((2.2, 0.15, 1.8)), _rotation(7)))
    parts.append(_moved(cylinder(0.05, 2.5, 24), _rotation(8)))
    mesh = _objects(*parts)
    for within in (False, True):
        assert_same_segments(mesh, within, at_least=20)


def test_triangle_soup_over_three_decades_of_size():
    rng = np.random.default_rng(4)
    n = 1500
    size = 10 ** rng.uniform(-3, 0, n)
    centre = rng.uniform(-1, 1, (n, 3))
    v = (centre[:, None, :] + size[:, None, None] * rng.normal(size=(n, 3, 3))).reshape(-1, 3)
    f = np.arange(3 * n).reshape(n, 3)
    mesh = Mesh.from_objects([RawObject("soup", v, f)])
    assert_same_segments(mesh, True, at_least=50)
    halves = Mesh.from_objects([RawObject("a", v[:3 * (n // 2)], f[:n // 2]),
                                RawObject("b", v[3 * (n // 2):], f[n // 2:] - 3 * (n // 2))])
    assert_same_segments(halves, False, at_least=10)
