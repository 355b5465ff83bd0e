"""Corner groups (the corners of a vertex joined across smooth edges), from numpy and from the
compiled kernel, against a reference that walks the faces in plain Python: bow-tie vertices,
boundaries, creases, flipped faces and non-manifold edges, and scans with random crease sets."""

from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest

from nprcli.mesh.mesh import Mesh

MODELS = Path(__file__).resolve().parents[2] / "shared" / "models"


@pytest.fixture(autouse=True, params=["numpy", "compiled"])
def jit_mode(request, monkeypatch):
    """Every test both ways: the numpy code and the compiled kernel (nprcli/kernels/topology)."""
    monkeypatch.setenv("NPR_JIT", "0" if request.param == "numpy" else "1")


def reference_groups(faces: np.ndarray, split: set) -> np.ndarray:
    """Union-find over corners: two corners of vertex v in faces f, g sharing an edge (v, w)
    that has exactly the two faces f and g and is not in ``split`` are joined. Labels are
    numbered by each group's first corner."""
    faces = [tuple(int(x) for x in f) for f in faces]
    faces_of = defaultdict(list)
    for fi, f in enumerate(faces):
        for k in range(3):
            faces_of[frozenset((f[k], f[(k + 1) % 3]))].append(fi)
    parent = list(range(3 * len(faces)))

    def find(x):
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    for edge, fs in faces_of.items():
        if len(fs) != 2 or edge in split:
            continue
        for v in edge:
            a, b = (3 * fi + faces[fi].index(v) for fi in fs)
            ra, rb = find(a), find(b)
            parent[max(ra, rb)] = min(ra, rb)
    roots = [find(c) for c in range(len(parent))]
    number = {}
    for r in roots:
        number.setdefault(r, len(number))
    return np.array([number[r] for r in roots])


def groups_of(mesh: Mesh, split_pairs: set) -> np.ndarray:
    edges = [frozenset(map(int, e)) for e in mesh.edges]
    smooth = mesh.edge_face_count == 2
    for i, e in enumerate(edges):
        if e in split_pairs:
            smooth[i] = False
    return mesh._corner_groups(np.flatnonzero(smooth))


def raw_mesh(vertices, faces) -> Mesh:
    v = np.asarray(vertices, float)
    f = np.asarray(faces, np.int64)
    return Mesh(v, f, np.zeros(len(f), np.int64), ["part"])


def double_cone():
    """Two closed fans around one apex (a bow-tie vertex): two square pyramids tip to tip,
    each closed by its base."""
    v = [[0, 0, 0]]
    faces = []
    for z in (1.0, -1.0):
        ring = []
        for k in range(4):
            ring.append(len(v))
            v.append([np.cos(k * np.pi / 2), np.sin(k * np.pi / 2), z])
        for k in range(4):
            a, b = ring[k], ring[(k + 1) % 4]
            faces.append([0, a, b] if z > 0 else [0, b, a])
        faces += [[ring[0], ring[2], ring[1]], [ring[0], ring[3], ring[2]]] if z > 0 else \
            [[ring[0], ring[1], ring[2]], [ring[0], ring[2], ring[3]]]
    return v, faces


def test_bow_tie_keeps_two_fans():
    v, f = double_cone()
    mesh = raw_mesh(v, f)
    got = groups_of(mesh, set())
    np.testing.assert_array_equal(got, reference_groups(mesh.faces, set()))
    apex = np.flatnonzero(mesh.faces.reshape(-1) == 0)
    assert len(set(got[apex])) == 2


def test_open_strip_flipped_face_and_fin():
    # an open fan (boundary edges), one of its faces flipped, and two faces on edge (0, 1) besides
    # the fan's: a fin of three faces there, and edges (0, 8), (1, 8) shared by same-direction faces
    v = [[0, 0, 0]] + [[np.cos(a), np.sin(a), 0.1 * k] for k, a in enumerate(np.linspace(0, 5, 7))] + [[0, 0, 1]]
    f = [[0, k, k + 1] for k in range(1, 7)]
    f[2] = f[2][::-1]
    f += [[0, 1, 8], [8, 0, 1]]
    mesh = raw_mesh(v, f)
    np.testing.assert_array_equal(groups_of(mesh, set()), reference_groups(mesh.faces, set()))


@pytest.mark.parametrize("model", ["stanford-bunny.obj", "fandisk.obj", "truck.obj", "suzanne.obj"])
def test_scans_and_cad_with_random_creases(model):
    if not (MODELS / model).exists():
        raise FileNotFoundError(f"test model missing: {MODELS / model}")
    from nprcli import load
    mesh = load(MODELS / model)
    rng = np.random.default_rng(7)
    pick = rng.choice(len(mesh.edges), size=max(1, len(mesh.edges) // 50), replace=False)
    split = {frozenset(map(int, mesh.edges[i])) for i in pick}
    np.testing.assert_array_equal(groups_of(mesh, split), reference_groups(mesh.faces, split))
