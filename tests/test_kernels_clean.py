"""The compiled cleaning (``nprcli/kernels/clean.py``) gives exactly what the numpy code gives:
every array of ``_clean_object`` (same dtype, shape, order and float bits) and its report,
with ``NPR_JIT=1`` against ``NPR_JIT=0``, on shared models and seeded dirty meshes."""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import numpy as np
import pytest

from nprcli import jit
from nprcli.mesh import clean
from nprcli.mesh.load import RawObject, load_objects
from nprcli.mesh.shapes import icosphere
from nprcli.mesh.topology import edge_table
from tests.support import MODELS
from tests.test_degenerate_faces import cube_with_t_junction, quad_with_needle, split_vertex

SHARED = ["stanford-bunny.obj", "teapot.obj", "truck.obj", "suzanne.obj", "fandisk.obj", "spot.obj"]


def assert_same(a, b, path="result"):
    """a and b equal all the way down: arrays of the same dtype, shape and bits."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        assert isinstance(a, np.ndarray) and isinstance(b, np.ndarray), path
        assert a.dtype == b.dtype and a.shape == b.shape, (path, a.dtype, b.dtype, a.shape, b.shape)
        assert a.tobytes() == b.tobytes(), path
    elif isinstance(a, tuple):
        assert type(a) is type(b) and len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, f"{path}[{i}]")
    elif dataclasses.is_dataclass(a):
        assert dataclasses.asdict(a) == dataclasses.asdict(b), (path, a, b)
    else:
        assert a == b, (path, a, b)


def both(monkeypatch, fn, *args):
    """fn(*args) on the numpy code and on the kernels (checked to be used), compared; the
    numpy result. An exception must be the same both ways."""
    out = []
    for mode in ("0", "1"):
        monkeypatch.setenv("NPR_JIT", mode)
        before = jit.calls.get("clean", 0)
        try:
            out.append(fn(*args))
        except Exception as e:  # noqa: BLE001  compared below
            out.append(e)
        assert (jit.calls.get("clean", 0) > before) == (mode == "1")
    a, b = out
    if isinstance(a, Exception) or isinstance(b, Exception):
        assert type(a) is type(b) and str(a) == str(b), (a, b)
        return a
    assert_same(a, b)
    return a


def clean_both(monkeypatch, v, f):
    return both(monkeypatch, clean._clean_object, RawObject("m", np.asarray(v, float), np.asarray(f)))


# ------------------------------------------------------------- meshes ---

def grid(n, rng):
    """A wavy n x n height field: (n*n, 3) vertices, (2 (n-1)^2, 3) faces, rows shuffled."""
    x, y = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n))
    v = np.stack([x.ravel(), y.ravel(), 0.1 * np.sin(5 * x.ravel()) * np.cos(3 * y.ravel())], axis=1)
    i = np.arange(n * n).reshape(n, n)
    a, b, c, d = i[:-1, :-1].ravel(), i[:-1, 1:].ravel(), i[1:, 1:].ravel(), i[1:, :-1].ravel()
    f = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    return v, f[rng.permutation(len(f))]


def dirty(seed, n=40):
    """A grid with seeded dirt: unreferenced and duplicated vertices (to weld), repeated faces
    (corners rotated or reversed), degenerate faces, collinear slivers on edges, needles and
    flipped faces."""
    rng = np.random.default_rng(seed)
    v, f = grid(n, rng)
    nf = len(f)
    k = rng.integers(0, 3, 30)
    pick = rng.choice(nf, 30, replace=False)
    a, b = f[pick, k], f[pick, (k + 1) % 3]
    t = np.where(rng.random(30) < 0.5, 0.5, rng.uniform(-1.0, 2.0, 30))
    t[:6] = [1e-6, 1 - 1e-6, 1 + 1e-6, -1e-6, 0.25, 0.75]
    mids = v[a] + t[:, None] * (v[b] - v[a])
    slivers = np.stack([a, len(v) + np.arange(30), b], axis=1)
    v = np.concatenate([v, mids])
    copies = rng.choice(n * n, 25, replace=False)           # duplicated vertices, some faces moved onto them
    copy_of = np.full(len(v), -1)
    copy_of[copies] = len(v) + np.arange(25)
    v = np.concatenate([v, v[copies], rng.random((7, 3))])  # and 7 unreferenced
    on = (copy_of[f] >= 0) & (rng.random(nf) < 0.5)[:, None]
    f = f.copy()
    f[on] = copy_of[f[on]]
    dup = f[rng.choice(nf, 20, replace=False)]
    dup = np.where(rng.random(20)[:, None] < 0.5, np.roll(dup, 1, axis=1), dup[:, ::-1])
    degenerate = f[rng.choice(nf, 5, replace=False)].copy()
    degenerate[:, 2] = degenerate[:, 0]
    needle = rng.choice(nf, 3, replace=False)               # a vertex 1e-7 from a neighbour
    u, w = f[needle, 0], f[needle, 1]
    v[w] = v[u] + 1e-7 * (v[w] - v[u])
    flip = rng.random(nf) < 0.1
    f[flip] = f[flip][:, ::-1]
    return v, np.concatenate([f, slivers, dup, degenerate])[rng.permutation(nf + 55)]


# --------------------------------------------------------------- tests ---

def test_assert_same_sees_one_bit():
    """The comparison is exact: one ulp, a dtype or an order differs."""
    a = np.array([[1.0, 2.0, 3.0]])
    with pytest.raises(AssertionError):
        assert_same(a, np.nextafter(a, 4.0))
    with pytest.raises(AssertionError):
        assert_same(a, a.astype(np.float32))
    with pytest.raises(AssertionError):
        assert_same(np.arange(3), np.arange(3)[::-1])


def test_small_meshes_never_load_kernels(monkeypatch):
    """Unless asked, the kernels are for big meshes; other dtypes always take the numpy code."""
    monkeypatch.delenv("NPR_JIT", raising=False)
    v, f = grid(8, np.random.default_rng(0))
    assert clean._kernels(v, f) is None
    monkeypatch.setenv("NPR_JIT", "1")
    assert clean._kernels(v, f) is not None
    assert clean._kernels(v.astype(np.float32), f) is None


def test_bunny_does_not_import_numba():
    bunny = MODELS / "stanford-bunny.obj"
    code = ("import os, sys; os.environ.pop('NPR_JIT', None); from nprcli.mesh.load import load_objects; "
            "from nprcli.mesh.clean import _clean_object; "
            f"[_clean_object(o) for o in load_objects({str(bunny)!r})]; assert 'numba' not in sys.modules")
    subprocess.run([sys.executable, "-c", code], check=True)


@pytest.mark.parametrize("name", SHARED)
def test_shared_models(monkeypatch, name):
    for o in load_objects(MODELS / name):   # a missing model fails the test
        both(monkeypatch, clean._clean_object, o)


@pytest.mark.parametrize("seed", range(8))
def test_dirty_meshes(monkeypatch, seed):
    v, f = dirty(seed)
    c = clean_both(monkeypatch, v, f)
    r = c.report
    assert r.welded and r.duplicate_faces_dropped and r.degenerate_dropped and r.near_degenerate_dropped
    assert r.sliver_vertices_merged and r.unreferenced_dropped and r.faces_reoriented


def test_dirty_int32_faces(monkeypatch):
    v, f = dirty(11)
    c = both(monkeypatch, clean._clean_object, RawObject("m", v, f.astype(np.int32)))
    assert c.faces.dtype == np.int64


@pytest.mark.parametrize("steps", [[0.5], [1 / 3, 2 / 3], [0.2, 0.5, 0.9]], ids=str)
def test_t_junctions(monkeypatch, steps):
    v, f, n = cube_with_t_junction(steps)
    assert clean_both(monkeypatch, v, f).report.t_junctions_split == n


@pytest.mark.parametrize("offset", [0.6e-9, 1e-9, 3e-9])
def test_point_like_faces(monkeypatch, offset):
    v, f, _ = split_vertex(offset)
    assert clean_both(monkeypatch, v, f).report.sliver_vertices_merged


def test_needle(monkeypatch):
    assert clean_both(monkeypatch, *quad_with_needle()).report.near_degenerate_dropped == 1


def test_soup_welds(monkeypatch):
    """Every face on its own three vertices (as in STL): the weld joins them all."""
    v, f = icosphere(2)
    c = clean_both(monkeypatch, v[f.reshape(-1)], np.arange(3 * len(f)).reshape(-1, 3))
    assert c.report.welded == 3 * len(f) - len(v)


def test_copies(monkeypatch):
    """A translated copy takes over the original's cleaning (``like``) the same way both ways."""
    v, f = dirty(3)
    first = RawObject("a", v, f)
    other = RawObject("b", v + 0.25, f)
    like = both(monkeypatch, lambda: clean._clean_object(first, copied=True))
    both(monkeypatch, lambda: clean._clean_object(other, like))


@pytest.mark.parametrize("case", ["one", "one_degenerate", "slivers_only", "no_faces", "empty"])
def test_tiny(monkeypatch, case):
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0.5, 0, 0]], float)
    f = {"one": [[0, 1, 2]], "one_degenerate": [[0, 1, 1]], "slivers_only": [[0, 3, 1], [0, 1, 3]],
         "no_faces": np.zeros((0, 3), int), "empty": np.zeros((0, 3), int)}[case]
    if case == "empty":
        v = np.zeros((0, 3))
    clean_both(monkeypatch, v, np.asarray(f, np.int64).reshape(-1, 3))


@pytest.mark.parametrize("seed", range(4))
def test_parts(monkeypatch, seed):
    """The compiled pieces one by one, on the dirty meshes' arrays."""
    v, f = dirty(seed)
    lo, diagonal = both(monkeypatch, lambda: clean._box(v, clean._kernels(v, f)))
    both(monkeypatch, lambda: clean._weld(v, f, lo, diagonal, clean._kernels(v, f)))
    both(monkeypatch, lambda: clean._referenced(v, f, clean._kernels(v, f)))
    both(monkeypatch, lambda: clean._drop_unused(v, f, clean._kernels(v, f)))
    both(monkeypatch, lambda: clean._shape(v, f, 1e-3, clean._kernels(v, f)))
    both(monkeypatch, lambda: clean._distinct_faces(f, len(v), clean._kernels(v, f)))
    both(monkeypatch, lambda: clean._distinct_faces(f[:, ::-1], 2 ** 21, clean._kernels(v, f)))  # keys too wide to pack
    g = f[(f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])]
    table = edge_table(g, len(v))
    both(monkeypatch, lambda: clean._winding_flipped(g, table.halves, clean._kernels(v, g)))
    both(monkeypatch, lambda: clean.orient_faces(v, g, table, None, clean._kernels(v, g)))
