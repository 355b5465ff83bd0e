"""Randomized silhouette search (Markosian et al. 1997) with temporal coherence.

Instead of testing every mesh edge for a front/back change, test a random fraction of them,
chosen with probability growing with the dihedral angle (sharp edges are silhouettes far more
often than flat ones), then trace every silhouette edge found along its loop: silhouette edges
meet at shared vertices, so at each end the edges around the vertex are tried, turning through
the back-facing side, until the facing flips. Long loops are found from any one of their edges.
What sampling misses are small loops (a face or two flipped against their neighbours, common
on scans); they sit in the band where the surface grazes the view, beside the long loops, and
a last pass tests the grazing faces around every silhouette vertex found.

For frame sequences the previous frame's silhouette edges are the seeds: those still
silhouettes are traced at once; from the others a short walk across faces moves toward the
camera-facing side (from a back-facing start) or away from it (from a front-facing one),
following the facing function n·v toward its zero, and testing the edges passed. A smaller
random sample catches loops that appear.

Every front/back test of an edge is counted in ``edges_tested`` (each edge at most once per
frame); only the faces of tested edges have their facing computed.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from nprcli.camera import Camera
from nprcli.mesh.mesh import Mesh

DEFAULT_FRACTION = 0.02
GRAZING = 0.12          # |cos(normal, view)| of the faces whose edges explore_band tests
BAND_ROUNDS = 5
MAX_TURN = 16           # edges tried around one vertex before a turn gives up
WEIGHT_POWER = 2.0
WALK_STEPS = 6          # faces walked from a stale seed
COHERENT_FRACTION = 0.25  # of the random fraction, still sampled each later frame


@dataclass
class SearchResult:
    edges: np.ndarray            # sorted silhouette edge ids found
    edges_tested: int
    seeds: int = 0               # silhouette edges found by sampling / seeding, before tracing
    sampled: int = 0             # edges tested at random


def _centers(mesh: Mesh, faces: np.ndarray) -> np.ndarray:
    """(K, 3) centroids of the given faces (the same bits as ``face_centers[faces]``)."""
    return mesh.vertices[mesh.faces[faces]].mean(axis=1)


class _Tester:
    """Front/back tests of edges, each counted once; face facing computed on demand."""

    def __init__(self, mesh: Mesh, camera: Camera):
        self.mesh, self.camera = mesh, camera
        self.tested = np.zeros(len(mesh.edges), bool)
        self.is_sil = np.zeros(len(mesh.edges), bool)
        self.facing = np.full(len(mesh.faces), np.nan)   # n·v, computed lazily
        self.count = 0

    def face_values(self, faces: np.ndarray) -> np.ndarray:
        need = faces[np.isnan(self.facing[faces])]
        if len(need):
            need = np.unique(need)
            m = self.mesh
            view = self.camera.view_vectors(_centers(m, need))
            n = m.normals_of(need)
            self.facing[need] = n[:, 0] * view[:, 0] + n[:, 1] * view[:, 1] + n[:, 2] * view[:, 2]
        return self.facing[faces]

    def grazes(self, faces: np.ndarray, limit: float) -> np.ndarray:
        """(K,) True where the face's normal is within ``limit`` (|cos|) of perpendicular to
        the view."""
        length = np.linalg.norm(self.camera.view_vectors(_centers(self.mesh, faces)), axis=-1)
        return np.abs(self.face_values(faces)) < limit * np.maximum(length, 1e-300)

    def test(self, edges: np.ndarray) -> np.ndarray:
        """Test the untested among ``edges``; returns the newly found silhouette edges."""
        e = np.unique(edges[~self.tested[edges]])
        if len(e) == 0:
            return e
        self.tested[e] = True
        self.count += len(e)
        m = self.mesh
        f0, f1 = m.edge_faces[e, 0], m.edge_faces[e, 1]
        two = f1 >= 0
        a = np.sign(self.face_values(f0))
        b = np.where(two, np.sign(self.face_values(np.maximum(f1, 0))), 0)
        b = np.where(m._winding_flipped[e], -b, b)
        sil = e[two & (a * b < 0)]
        self.is_sil[sil] = True
        return sil


def _incident(csr, verts: np.ndarray) -> np.ndarray:
    off, ids = csr
    n = off[verts + 1] - off[verts]
    start = np.repeat(off[verts], n)
    k = np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)
    return ids[start + k]


def trace_loops(tester: _Tester, seeds: np.ndarray, max_turn: int = MAX_TURN) -> None:
    """Follow silhouette loops from ``seeds`` (silhouette edge ids), Markosian-style: at each
    end of a silhouette edge, turn around the end vertex through the back-facing faces, one
    edge at a time, until the facing flips; that edge continues the loop. A turn costs about
    half a vertex's edges instead of all of them; where several loops meet at a vertex, the
    branches a turn does not reach are left to other seeds and to ``explore_band``."""
    mesh = tester.mesh
    faces, face_edges, edge_faces, edges = mesh.faces, mesh.face_edges, mesh.edge_faces, mesh.edges
    expanded = np.zeros(len(edges), bool)
    frontier = np.unique(seeds)
    while len(frontier):
        expanded[frontier] = True
        came = np.repeat(frontier, 2)
        v = edges[frontier].reshape(-1)
        f0, f1 = edge_faces[came, 0], edge_faces[came, 1]
        two = f1 >= 0
        came, v, f0, f1 = came[two], v[two], f0[two], f1[two]
        g = np.where(tester.face_values(f0) < 0, f0, f1)         # start on the back-facing side
        found = []
        for _ in range(max_turn):
            if len(g) == 0:
                break
            r = np.arange(len(g))
            j = np.argmax(faces[g] == v[:, None], axis=1)          # v's corner in face g
            fe = face_edges[g]
            a, b = fe[r, j], fe[r, (j + 2) % 3]                    # g's two edges at v
            out = np.where(a == came, b, a)
            tester.test(out)
            hit = tester.is_sil[out]
            found.append(out[hit])
            g, v, out = g[~hit], v[~hit], out[~hit]
            e0, e1 = edge_faces[out, 0], edge_faces[out, 1]
            nxt = np.where(e0 == g, e1, e0)                         # across the edge, still back-facing
            ok = (nxt >= 0) & (nxt != g)
            g, v, came = nxt[ok], v[ok], out[ok]
        new = np.unique(np.concatenate(found)) if found else np.zeros(0, np.int64)
        frontier = new[~expanded[new]]


def _vertex_faces(mesh: Mesh):
    """CSR (offsets (V+1,), face ids) of the faces around each vertex."""
    v = mesh.faces.reshape(-1)
    order = np.argsort(v, kind="stable")
    counts = np.bincount(v, minlength=len(mesh.vertices))
    return np.concatenate([[0], np.cumsum(counts)]), np.repeat(np.arange(len(mesh.faces)), 3)[order]


def explore_band(tester: _Tester, vertex_faces, rounds: int = BAND_ROUNDS,
                 grazing: float = GRAZING) -> None:
    """Small loops (a face or two flipped against their neighbours) hide where the surface
    grazes the view, which is right beside the long loops. Around every silhouette vertex
    found, test the edges of the fan faces that graze the view (|cos| below ``grazing``) and
    trace what turns up; repeat while that finds more."""
    mesh = tester.mesh
    seen = np.zeros(len(mesh.faces), bool)
    for _ in range(rounds):
        verts = np.unique(mesh.edges[np.flatnonzero(tester.is_sil)].reshape(-1))
        faces = np.unique(_incident(vertex_faces, verts))
        faces = faces[~seen[faces]]
        seen[faces] = True
        if len(faces) == 0:
            return
        graze = faces[tester.grazes(faces, grazing)]
        new = tester.test(mesh.face_edges[graze].reshape(-1))
        if len(new) == 0:
            return
        trace_loops(tester, new)


def dihedral_weights(mesh: Mesh) -> np.ndarray:
    """Sampling weight per edge: its dihedral angle (radians) plus a floor so flat regions
    are still sampled; boundary edges weigh nothing (never silhouettes)."""
    ang = np.arccos(np.clip(mesh.edge_cos_dihedral, -1.0, 1.0))
    ang = np.nan_to_num(ang, nan=0.0)
    w = ang ** WEIGHT_POWER + 0.05 * (float((ang ** WEIGHT_POWER).mean()) + 1e-12)
    w[mesh.edge_faces[:, 1] < 0] = 0.0
    return w


def random_search(mesh: Mesh, camera: Camera, fraction: float = DEFAULT_FRACTION, seed: int = 0,
                  weights: np.ndarray | None = None, rng=None, vertex_faces=None,
                  band: bool = True) -> SearchResult:
    """Test ``fraction`` of the edges at random (dihedral-weighted), trace the loops found,
    then look for small loops in the grazing band beside them (``band``)."""
    tester = _Tester(mesh, camera)
    rng = rng if rng is not None else np.random.default_rng(seed)
    sample = _sample(mesh, fraction, weights, rng)
    found = tester.test(sample)
    trace_loops(tester, found)
    if band:
        explore_band(tester, vertex_faces if vertex_faces is not None else _vertex_faces(mesh))
    return SearchResult(np.flatnonzero(tester.is_sil), tester.count, len(found), len(sample))


def _sample(mesh, fraction, weights, rng) -> np.ndarray:
    w = dihedral_weights(mesh) if weights is None else weights
    n_edges = int((w > 0).sum())
    k = min(n_edges, max(1, int(round(fraction * len(mesh.edges)))))
    if k <= 0:
        return np.zeros(0, np.int64)
    # Efraimidis-Spirakis: the k largest u^(1/w) are a weighted sample without replacement
    with np.errstate(divide="ignore"):
        key = np.where(w > 0, np.log(rng.random(len(w))) / np.where(w > 0, w, 1.0), -np.inf)
    return np.argpartition(-key, k - 1)[:k]


def _walk(tester: _Tester, seeds: np.ndarray, steps: int) -> np.ndarray:
    """From stale seed edges, walk across faces toward the facing function's zero, testing
    the edges of every face passed. Returns the silhouette edges found."""
    mesh = tester.mesh
    found = []
    face = mesh.edge_faces[seeds, 0]
    for _ in range(steps):
        if len(face) == 0:
            break
        fe = mesh.face_edges[face]                              # (S, 3)
        hit = tester.test(fe.reshape(-1))
        if len(hit):
            found.append(hit)
        done = tester.is_sil[fe].any(axis=1)
        face, fe = face[~done], fe[~done]
        if len(face) == 0:
            break
        ef = mesh.edge_faces[fe]                                # (S, 3, 2)
        other = np.where(ef[..., 0] == face[:, None], ef[..., 1], ef[..., 0])
        valid = other >= 0
        val = np.where(valid, tester.face_values(np.maximum(other, 0)), np.nan)
        here = tester.face_values(face)
        # back-facing: toward the camera (larger n·v); front-facing: away (smaller)
        score = np.where(here[:, None] < 0, val, -val)
        score = np.where(valid, score, -np.inf)
        face = other[np.arange(len(face)), np.argmax(score, axis=1)]
        face = face[face >= 0]
        face = np.unique(face)
    return np.concatenate(found) if found else np.zeros(0, np.int64)


def coherent_search(mesh: Mesh, camera: Camera, previous: np.ndarray, fraction: float = DEFAULT_FRACTION,
                    seed: int = 0, steps: int = WALK_STEPS, weights=None, rng=None,
                    vertex_faces=None, band: bool = True) -> SearchResult:
    """One frame seeded with the previous frame's silhouette edges (see the module notes)."""
    tester = _Tester(mesh, camera)
    rng = rng if rng is not None else np.random.default_rng(seed)
    previous = np.asarray(previous, np.int64)
    still = tester.test(previous)
    stale = previous[~tester.is_sil[previous]]
    moved = _walk(tester, stale, steps)
    sample = _sample(mesh, fraction * COHERENT_FRACTION, weights, rng) if fraction > 0 else np.zeros(0, np.int64)
    fresh = tester.test(sample)
    seeds = np.unique(np.concatenate([still, moved, fresh]))
    trace_loops(tester, seeds)
    if band:
        explore_band(tester, vertex_faces if vertex_faces is not None else _vertex_faces(mesh))
    return SearchResult(np.flatnonzero(tester.is_sil), tester.count, len(seeds), len(sample))


@dataclass
class SilhouetteTracker:
    """Frame-to-frame search over one mesh: the first frame searches at random, later ones
    start from the previous frame's silhouette."""

    mesh: Mesh
    fraction: float = DEFAULT_FRACTION
    seed: int = 0
    steps: int = WALK_STEPS
    previous: np.ndarray | None = None
    history: list = field(default_factory=list)

    def __post_init__(self):
        self._vertex_faces = _vertex_faces(self.mesh)
        self._weights = dihedral_weights(self.mesh)
        self._rng = np.random.default_rng(self.seed)

    def frame(self, camera: Camera) -> SearchResult:
        if self.previous is None:
            r = random_search(self.mesh, camera, self.fraction, weights=self._weights, rng=self._rng,
                              vertex_faces=self._vertex_faces)
        else:
            r = coherent_search(self.mesh, camera, self.previous, self.fraction, steps=self.steps,
                                weights=self._weights, rng=self._rng, vertex_faces=self._vertex_faces)
        self.previous = r.edges
        self.history.append(r)
        return r


def edge_image_length(mesh: Mesh, camera: Camera, edges: np.ndarray) -> float:
    """Total image length (px) of mesh edges."""
    if len(edges) == 0:
        return 0.0
    xy, _ = camera.project(mesh.vertices[mesh.edges[edges]])
    return float(np.hypot(*(xy[:, 1] - xy[:, 0]).T).sum())


def recall(mesh: Mesh, camera: Camera, found: np.ndarray, truth: np.ndarray) -> float:
    """Image-length fraction of the exhaustive silhouette edges that were found."""
    total = edge_image_length(mesh, camera, truth)
    got = edge_image_length(mesh, camera, np.intersect1d(found, truth))
    return got / total if total > 0 else 1.0
