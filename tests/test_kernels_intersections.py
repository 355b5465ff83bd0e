"""The numba kernels of the intersection search (nprcli/kernels/intersections.py) against the
numpy code they stand in for: the same boxes, the same grid entries, the same tested pairs,
and from ``intersection_segments`` the same segments bit for bit (NPR_JIT=1 against 0)."""

import numpy as np
import pytest

from nprcli import jit
from nprcli.lines import broad_phase
from nprcli.lines.intersections import (
    _boxes_meet,
    _cross,
    _dot,
    _face_boxes,
    _share_vertex,
    intersection_segments,
    triangle_pairs_segments,
)
from nprcli.mesh.load import RawObject, load_objects
from nprcli.mesh.mesh import Mesh
from nprcli.mesh.shapes import icosphere
from tests.support import MODELS

FIELDS = ("p", "normal", "kind", "face", "verts", "keys", "front", "face2")


@pytest.fixture
def kern(monkeypatch):
    """The kernel module, which must load here (numba is a dependency of the big-mesh path)."""
    monkeypatch.setenv("NPR_JIT", "1")
    module = jit.kernels("intersections", 0)
    assert module is not None, "the intersections kernels did not load"
    return module


def _both(monkeypatch, mesh: Mesh, within: bool = True):
    """intersection_segments of mesh with the numpy code, then with the kernels."""
    monkeypatch.setenv("NPR_JIT", "0")
    before = jit.calls.get("intersections", 0)
    plain = intersection_segments(mesh, within_objects=within)
    assert jit.calls.get("intersections", 0) == before
    monkeypatch.setenv("NPR_JIT", "1")
    fast = intersection_segments(mesh, within_objects=within)
    assert jit.calls.get("intersections", 0) > before, "the kernels were not used"
    return plain, fast


def _assert_same(plain, fast):
    (a, pa), (b, pb) = plain, fast
    assert np.array_equal(pa, pb)
    for name in FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype and np.array_equal(x, y), name


def _soup(n: int, seed: int, scale: float = 0.3):
    """(vertices (3n, 3), faces (n, 3)) random triangles in the unit cube, crossing each other."""
    rng = np.random.default_rng(seed)
    centre = rng.uniform(0, 1, (n, 1, 3))
    v = (centre + rng.normal(0, scale, (n, 3, 3))).reshape(-1, 3)
    return v, np.arange(3 * n).reshape(n, 3)


def _lattice_soup(n: int, seed: int, side: int = 6):
    """(vertices, faces) random triangles with corners on an integer lattice: boxes that touch
    exactly, coplanar and edge-on faces, many equal grid keys."""
    rng = np.random.default_rng(seed)
    corner = rng.integers(0, side, (n, 1, 3))
    v = (corner + rng.integers(0, 3, (n, 3, 3))).reshape(-1, 3).astype(float)
    return v, np.arange(3 * n).reshape(n, 3)


def _rotated(v: np.ndarray, angle: float, axis: int = 1) -> np.ndarray:
    """Points v (N, 3) turned by angle about an axis through their mean."""
    c, s = np.cos(angle), np.sin(angle)
    a, b = [k for k in range(3) if k != axis]
    r = np.eye(3)
    r[a, a], r[a, b], r[b, a], r[b, b] = c, -s, s, c
    m = v.mean(axis=0)
    return (v - m) @ r.T + m


def _cube(lo, size: float = 1.0):
    """(vertices (8, 3), faces (12, 3)) an axis-aligned cube."""
    v = np.array([(x, y, z) for z in (0, 1) for y in (0, 1) for x in (0, 1)], float) * size + np.asarray(lo, float)
    f = np.array([[0, 2, 1], [1, 2, 3], [4, 5, 6], [5, 7, 6], [0, 1, 4], [1, 5, 4],
                  [2, 6, 3], [3, 6, 7], [0, 4, 2], [2, 4, 6], [1, 3, 5], [3, 7, 5]])
    return v, f


def _one(*parts) -> Mesh:
    """One object of all parts (vertices, faces)."""
    v = np.vstack([p[0] for p in parts])
    offsets = np.cumsum([0] + [len(p[0]) for p in parts[:-1]])
    f = np.vstack([p[1] + o for p, o in zip(parts, offsets)])
    return Mesh.from_objects([RawObject("one", v, f)])


def _many(*parts) -> Mesh:
    return Mesh.from_objects([RawObject(f"o{k}", v, f) for k, (v, f) in enumerate(parts)])


def _bunny():
    path = MODELS / "stanford-bunny.obj"
    assert path.exists(), f"shared model missing: {path}"
    (obj,) = load_objects(path)
    return obj.vertices, obj.faces


# ---- the kernels one by one ----

def test_face_boxes_match_numpy(kern):
    v, f = _soup(3000, 1)
    mesh = Mesh.from_objects([RawObject("soup", v, f)])
    for a, b in zip(_face_boxes(mesh), _face_boxes(mesh, kern)):
        assert np.array_equal(a, b)


@pytest.mark.parametrize("pad", [0.0, 1e-3])
def test_grid_entries_match_numpy(kern, pad):
    """The same multiset of (key, box, mask, high x) entries, boxes of one to many cells an axis."""
    rng = np.random.default_rng(2)
    n = 4000
    lo = rng.uniform(0, 1, (3, n))
    hi = lo + 10 ** rng.uniform(-3, -0.5, (3, n))
    ids = np.flatnonzero(rng.random(n) < 0.7)
    origin, cell = np.array([-0.1, -0.2, -0.05]), 0.01
    key, owner, mask, qhi = broad_phase._entries(lo, hi, ids, pad, origin, cell)
    assert (np.bincount(owner) > 8).any(), "no wide box"
    want = np.stack([key, (ids[owner] << kern.PAY_ID) | (mask.astype(np.int64) << kern.PAY_MASK) | qhi])
    got = np.stack(kern.entries(lo, hi, ids, pad, origin, cell))
    assert want.shape == got.shape
    assert np.array_equal(want[:, np.lexsort(want[::-1])], got[:, np.lexsort(got[::-1])])


@pytest.mark.parametrize("pad", [0.0, 1e-3])
def test_merged_entries_are_the_sorted_entries(kern, pad):
    """box_keys and merged_entries give the entries of ``entries`` sorted by key (boxes of one
    to many cells an axis, many equal keys), with the sentinel after them."""
    rng = np.random.default_rng(8)
    n = 5000
    lo = np.round(rng.uniform(0, 1, (3, n)), 1)
    hi = lo + np.where(rng.random((3, n)) < 0.02, 0.05, 10 ** rng.uniform(-3, -2, (3, n)))
    ids = np.flatnonzero(rng.random(n) < 0.7)
    origin, cell = np.array([-0.1, -0.2, -0.05]), 0.01
    want_key, want_pay = kern.entries(lo, hi, ids, pad, origin, cell)
    box_key, meta, count = kern.box_keys(lo, hi, ids, pad, origin, cell)
    wide = np.flatnonzero(((meta >> kern.META_CODE) & 15) == kern.WIDE)
    assert 0 < len(wide) < len(ids)
    wide_key, wide_pay = kern.entries(lo, hi, ids[wide], pad, origin, cell)
    by, order = np.argsort(wide_key), np.argsort(box_key)
    key, pay = kern.merged_entries(box_key[order], meta[order], count, wide_key[by], wide_pay[by])
    assert key[-1] == np.iinfo(np.int64).max and np.all(key[1:] >= key[:-1])
    got, want = np.stack([key[:-1], pay]), np.stack([want_key, want_pay])
    assert len(np.unique(key[:-1])) < len(key) - 100, "few equal keys"
    assert np.array_equal(want[:, np.lexsort(want[::-1])], got[:, np.lexsort(got[::-1])])


def _kept(chunks, lo, hi, fv, pad=0.0):
    """(K, 2) sorted unordered pairs of the chunks that the exact phase keeps."""
    out = []
    for i, j in chunks:
        keep = _boxes_meet(lo - pad, hi + pad, i, j) & ~_share_vertex(fv, i, j)
        out.append(np.stack([np.minimum(i, j), np.maximum(i, j)], axis=1)[keep])
    pairs = np.concatenate(out + [np.zeros((0, 2), np.int32)]).astype(np.int64)
    assert len(np.unique(pairs, axis=0)) == len(pairs), "a pair came out twice"
    return pairs[np.lexsort(pairs.T[::-1])]


def _faces_of_boxes(n, seed):
    """(n, 3) int32 corners: faces sharing vertices with their neighbours in id."""
    rng = np.random.default_rng(seed)
    return np.stack([np.arange(n), np.arange(n) + 1, rng.integers(0, n, n)], axis=1).astype(np.int32)


@pytest.mark.parametrize("soup", [_soup, _lattice_soup])
def test_straddling_is_the_exact_tests_first_step(kern, soup):
    """The pairs kept are those whose faces both have a plane and cross each other's, with
    signs from numpy's own operations; the exact test gives the same segments from them."""
    v, f = soup(3000, 6)
    f = np.vstack([f, [[0, 0, 1], [3, 4, 5]]])   # a zero-area face
    v[f[-1]] = [[0.0, 0.0, 0.0], [1.0, 1.0, 1.0], [2.0, 2.0, 2.0]]
    mesh = Mesh.from_objects([RawObject("soup", v, f)])
    rng = np.random.default_rng(7)
    fa = rng.integers(0, len(mesh.faces), 200000)
    fb = rng.integers(0, len(mesh.faces), 200000)
    A, B = mesh.vertices[mesh.faces[fa]], mesh.vertices[mesh.faces[fb]]
    nA = _cross(A[:, 1] - A[:, 0], A[:, 2] - A[:, 0])
    nB = _cross(B[:, 1] - B[:, 0], B[:, 2] - B[:, 0])
    pos_b = _dot(B - A[:, None, 0], nA[:, None, :]) >= 0
    pos_a = _dot(A - B[:, None, 0], nB[:, None, :]) >= 0
    mixed = ((pos_a[:, 0] != pos_a[:, 1]) | (pos_a[:, 1] != pos_a[:, 2])) & \
        ((pos_b[:, 0] != pos_b[:, 1]) | (pos_b[:, 1] != pos_b[:, 2]))
    want = mixed & (np.abs(nA).sum(axis=1) > 0) & (np.abs(nB).sum(axis=1) > 0)
    got = np.zeros(len(fa), bool)
    kern.straddling(mesh.vertices, mesh.faces, fa, fb, got)
    assert 0 < want.sum() < len(fa)
    assert np.array_equal(want, got)
    whole, part = triangle_pairs_segments(mesh, fa, fb), triangle_pairs_segments(mesh, fa[got], fb[got])
    assert len(whole[0]) > 100
    for x, y in zip(whole, part):
        assert np.array_equal(x, y)


def _mixed_boxes(n, seed):
    """(3, n) corners of boxes of sizes over three decades, a few as long as the scene."""
    rng = np.random.default_rng(seed)
    lo = rng.uniform(-1, 1, (3, n))
    return lo, lo + 10 ** rng.uniform(-3, 0, (1, n)) * rng.uniform(0.2, 1.0, (3, n))


def _lattice_boxes(n, seed):
    """(3, n) corners on an integer lattice: many boxes touching exactly, flat ones, equal keys."""
    rng = np.random.default_rng(seed)
    lo = rng.integers(0, 12, (3, n)).astype(float)
    return lo, lo + rng.integers(0, 3, (3, n))


@pytest.mark.parametrize("boxes", [_mixed_boxes, _lattice_boxes])
@pytest.mark.parametrize("seed", [3, 4])
def test_tested_pairs_match_numpy(kern, boxes, seed):
    """candidate_pairs with the kernels gives what the numpy grid gives and the exact phase's
    box and vertex filters keep (several levels, a few huge boxes, boxes that only touch)."""
    n = 6000
    lo, hi = boxes(n, seed)
    fv = _faces_of_boxes(n, seed)
    base = max(float(np.median((hi - lo).max(axis=0))), broad_phase.min_base(lo.min(axis=1), hi.max(axis=1)))
    origin = lo.min(axis=1) - base
    for pad in (0.0, 1e-4):
        want = _kept(broad_phase.candidate_pairs(lo, hi, base, origin, pad), lo, hi, fv, pad)
        got = _kept(broad_phase.candidate_pairs(lo, hi, base, origin, pad, corners=fv, kern=kern), lo, hi, fv, pad)
        assert len(want) > 100
        assert np.array_equal(want, got)
    side = np.random.default_rng(seed).random(n) < 0.4
    want = _kept(broad_phase.cross_candidate_pairs(lo, hi, side, base, origin), lo, hi, fv)
    got = _kept(broad_phase.cross_candidate_pairs(lo, hi, side, base, origin, fv, kern), lo, hi, fv)
    assert len(want) > 100 and np.array_equal(want, got)


def test_walk_resumes_where_its_chunk_filled(kern, monkeypatch):
    """Tiny output chunks (the walk stops mid-run and goes on) and many probes (two threads):
    the same pairs."""
    v, f = _soup(5000, 5, 0.04)
    mesh = Mesh.from_objects([RawObject("soup", v, f)])
    monkeypatch.setenv("NPR_JIT", "1")
    whole = intersection_segments(mesh, within_objects=True)
    monkeypatch.setattr(broad_phase, "TESTED_CHUNK", 61)
    monkeypatch.setattr(broad_phase, "SWEEP_BLOCK", 256)
    assert len(whole[0]) > 1000
    _assert_same(whole, intersection_segments(mesh, within_objects=True))


# ---- the public search, numpy against kernels ----

@pytest.mark.parametrize("seed", [11, 12, 13])
def test_random_soups(monkeypatch, seed):
    v, f = _soup(4000, seed, 0.05)
    plain, fast = _both(monkeypatch, Mesh.from_objects([RawObject("soup", v, f)]))
    assert len(plain[0]) > 1000
    _assert_same(plain, fast)


@pytest.mark.parametrize("seed", [14, 15])
def test_lattice_soups(monkeypatch, seed):
    v, f = _lattice_soup(3000, seed)
    mesh = Mesh.from_objects([RawObject("soup", v, f)])
    plain, fast = _both(monkeypatch, mesh)
    assert len(plain[0]) > 1000
    _assert_same(plain, fast)
    half = len(f) // 2
    plain, fast = _both(monkeypatch, _many((v, f[:half]), (v, f[half:])))
    assert len(plain[0]) > 500
    _assert_same(plain, fast)


def test_random_soups_as_objects(monkeypatch):
    """Several objects, each crossing itself and the others, some translated copies."""
    parts = [_soup(800, 20 + k, 0.1) for k in range(3)]
    parts.append((parts[0][0] + [0.3, 0.0, 0.1], parts[0][1]))
    mesh = _many(*parts)
    for within in (True, False):
        plain, fast = _both(monkeypatch, mesh, within)
        assert len(plain[0]) > 100
        _assert_same(plain, fast)


def test_bunny_through_its_turned_copy(monkeypatch):
    """A shared model merged with a rotated copy of itself: as one object, then as two."""
    v, f = _bunny()
    turned = (_rotated(v, 0.35), f)
    for mesh in (_one((v, f), turned), _many((v, f), turned)):
        plain, fast = _both(monkeypatch, mesh)
        assert len(plain[0]) > 500
        _assert_same(plain, fast)


def test_spheres_and_copies(monkeypatch):
    (va, fa), (vb, fb) = icosphere(3), icosphere(3, 0.8, (0.9, 0.2, 0.1))
    v, f = np.vstack([va, vb]), np.vstack([fa, fb + len(va)])
    mesh = _many(*[(v + np.array([1.5 * k, 0.5 * k, 0.0]), f) for k in range(3)])
    plain, fast = _both(monkeypatch, mesh)
    assert len(plain[0]) > 100
    _assert_same(plain, fast)


def test_touching_cubes(monkeypatch):
    """Cubes sharing a face plane, an edge, a corner, and one pushed half into another."""
    parts = [_cube((0, 0, 0)), _cube((1, 0, 0)), _cube((1, 1, 0)), _cube((2, 2, 1)), _cube((0.5, 0.25, 0.5), 0.5),
             _cube((0.5, 0.5, 1)), _cube((1.5, -0.5, 0.5)), _cube((0.5, 1.5, -0.5))]   # stacked, offset
    for mesh in (_many(*parts), _one(*parts)):
        plain, fast = _both(monkeypatch, mesh)
        assert len(plain[0]) > 0
        _assert_same(plain, fast)


def test_degenerate_faces(monkeypatch):
    """Zero-area faces (a repeated corner, three points on a line) among crossing ones."""
    v, f = _soup(500, 30, 0.1)
    line = np.array([[0.2, 0.2, 0.2], [0.5, 0.5, 0.5], [0.8, 0.8, 0.8]])
    v = np.vstack([v, line])
    n = len(v)
    f = np.vstack([f, [[n - 3, n - 2, n - 1], [0, 0, 1], [5, 5, 5]]])
    plain, fast = _both(monkeypatch, Mesh.from_objects([RawObject("soup", v, f)]))
    assert len(plain[0]) > 100
    _assert_same(plain, fast)


def test_no_kernels_for_small_meshes(monkeypatch):
    """Unset NPR_JIT: a small mesh runs the numpy code."""
    monkeypatch.delenv("NPR_JIT", raising=False)
    before = jit.calls.get("intersections", 0)
    v, f = _soup(300, 40)
    intersection_segments(Mesh.from_objects([RawObject("soup", v, f)]), within_objects=True)
    assert jit.calls.get("intersections", 0) == before
