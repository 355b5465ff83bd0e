"""Feature-line extraction in object space: interpolated contours and mesh-edge lines.

Every extractor returns :class:`Segments`, a structure of arrays with one row per 3D segment.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nprcli import jit
from nprcli.camera import Camera
from nprcli.lines.types import LINE_TYPES, TYPE_CODE  # noqa: F401  (the codes Segments.kind holds)
from nprcli.mesh.corners import CornerNormals
from nprcli.mesh.mesh import Mesh

EDGE_TYPE_PRIORITY = ("section", "silhouette", "boundary", "crease", "fold")  # an edge in several goes to the first


@dataclass
class Segments:
    """S feature segments.

    p: (S, 2, 3) world endpoints; normal: (S, 2, 3) surface normal at the endpoints;
    kind: (S,) int8 index into LINE_TYPES; face: (S,) int64 carrying face;
    verts: (S, K) int64 mesh vertices whose incident faces a visibility ray ignores (-1 = none;
    K = 3 for contours and edges, 6 for intersections, which lie on two faces);
    keys: (S, 2) int64 endpoint ids: segments sharing a key are joined when chaining;
    front: (S,) bool, the carrying face faces the viewer (cusp detection on contours);
    face2: (S,) int64 the other face a mesh edge or an intersection lies on (-1 = none).
    """

    p: np.ndarray
    normal: np.ndarray
    kind: np.ndarray
    face: np.ndarray
    verts: np.ndarray
    keys: np.ndarray
    front: np.ndarray
    face2: np.ndarray

    def __len__(self) -> int:
        return len(self.kind)

    @staticmethod
    def empty() -> "Segments":
        return Segments(np.zeros((0, 2, 3)), np.zeros((0, 2, 3)), np.zeros(0, np.int8),
                        np.zeros(0, np.int64), np.zeros((0, 3), np.int64), np.zeros((0, 2), np.int64),
                        np.zeros(0, bool), np.zeros(0, np.int64))

    def take(self, idx) -> "Segments":
        return Segments(self.p[idx], self.normal[idx], self.kind[idx], self.face[idx],
                        self.verts[idx], self.keys[idx], self.front[idx], self.face2[idx])

    @staticmethod
    def concat(parts: list["Segments"]) -> "Segments":
        parts = [s for s in parts if len(s)]
        if not parts:
            return Segments.empty()
        width = max(s.verts.shape[1] for s in parts)
        verts = np.concatenate([np.pad(s.verts, ((0, 0), (0, width - s.verts.shape[1])), constant_values=-1)
                                for s in parts])
        out = [np.concatenate([getattr(s, f) for s in parts]) for f in ("p", "normal", "kind", "face")]
        return Segments(*out, verts, np.concatenate([s.keys for s in parts]),
                        np.concatenate([s.front for s in parts]), np.concatenate([s.face2 for s in parts]))


def _dot3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row dot product with a fixed evaluation order, so equal inputs give equal bits."""
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


class CornerViewDots:
    """d = n·(C − x) at the face corners, kept per corner group when the normals are
    (values (G,), label (F, 3)), else per corner (values (F, 3), label None)."""

    def __init__(self, values: np.ndarray, label: np.ndarray | None = None):
        self.values, self.label = values, label
        self._side = None

    def at(self, index) -> np.ndarray:
        """d at corners, indexed like an (F, 3) array: ``at(faces)``, ``at((faces, k))``."""
        return self.values[index] if self.label is None else self.values[self.label[index]]

    @property
    def side(self) -> np.ndarray:
        """(F, 3) bool s = [d >= 0], the sign rule every contour test uses."""
        if self._side is None:
            self._side = self.values >= 0 if self.label is None else (self.values >= 0)[self.label]
        return self._side

    def side_of(self, faces: np.ndarray) -> np.ndarray:
        """(K, 3) ``side`` of the given faces (without the whole array when not made)."""
        if self._side is not None or self.label is None:
            return self.side[faces]
        return self.values[self.label[faces]] >= 0

    def changing(self) -> np.ndarray:
        """(K,) ascending ids of the faces whose corner signs differ (the contour's faces)."""
        k = jit.kernels("topology", len(self.values) if self.label is None else len(self.label))
        if k is not None and self.label is not None and self._side is None:
            return k.sign_changes(self.values, self.label)
        s = self.side
        return np.flatnonzero((s[:, 0] != s[:, 1]) | (s[:, 1] != s[:, 2]))


def corner_view_dot(mesh: Mesh, corner_normals: np.ndarray, camera: Camera) -> CornerViewDots:
    """d = n·(C − x) at every face corner (perspective) or n·v (orthographic).

    Computed once per (mesh, normals, camera): refinement's contour test and the contour
    extraction share it when refinement leaves the mesh as it is."""
    view = (tuple(camera.eye), tuple(camera.forward), camera.ortho)
    hit = mesh.view_memo.corner_view_dot   # one entry: a frame sequence does not pile up
    if hit is not None and hit[0] is corner_normals and hit[1] == view:
        return hit[2]
    if isinstance(corner_normals, CornerNormals):  # once per corner group: the same numbers
        cn = corner_normals
        k = jit.kernels("topology", len(cn.label))
        if k is not None:
            d = CornerViewDots(k.group_view_dots(cn.table, np.asarray(cn.vertex, np.int64), mesh.vertices,
                                                 np.asarray(camera.eye, np.float64),
                                                 np.asarray(camera.forward, np.float64), bool(camera.ortho)), cn.label)
        else:
            p = mesh.vertices if cn.per_vertex else mesh.vertices[cn.vertex]
            d = CornerViewDots(camera.view_dot(cn.table, p), cn.label)
    else:
        d = CornerViewDots(_dot3(corner_normals, camera.view_vectors(mesh.vertices[mesh.faces])))
    mesh.view_memo.corner_view_dot = (corner_normals, view, d)
    return d


def face_front(mesh: Mesh, camera: Camera, faces: np.ndarray | None = None) -> np.ndarray:
    """(F,) +1 front-facing, -1 back-facing, 0 for zero-area faces (or (K,) for the given face
    ids). n·(C − x) is the same for every x on the face's plane: its first corner serves, no
    centroid needed. Cached per view: silhouettes, edge features and the random search all ask;
    a few faces asked for before that are computed alone."""
    view_key = (tuple(camera.eye), tuple(camera.forward), camera.ortho)
    hit = mesh.view_memo.face_front
    if hit is not None and hit[0] == view_key:
        return hit[1] if faces is None else hit[1][faces]
    if faces is not None and 8 * len(faces) < len(mesh.faces):
        return _face_front(mesh, camera, faces)
    front = _face_front(mesh, camera)
    mesh.view_memo.face_front = (view_key, front)
    return front if faces is None else front[faces]


def _face_front(mesh: Mesh, camera: Camera, faces: np.ndarray | None = None) -> np.ndarray:
    f = mesh.faces if faces is None else mesh.faces[faces]
    n = mesh.face_normals if faces is None else mesh.normals_of(faces)
    return np.sign(camera.view_dot(n, mesh.vertices[f[:, 0]])).astype(np.int8)


def contour_segments(mesh: Mesh, corner_normals: np.ndarray, camera: Camera) -> Segments:
    """Smooth contours (Hertzmann & Zorin): zero set of d = n·(C − x), interpolated on edges.

    Corners are labelled s = [d >= 0]; a triangle then has 0 or 2 sign changes, so at most one
    segment, and where d == 0 exactly the rule still closes every loop. Crossing points are
    computed from the edge's lower vertex id, so both faces of an edge give identical bits.
    """
    f = mesh.faces
    d = corner_view_dot(mesh, corner_normals, camera)
    faces = d.changing()
    if len(faces) == 0:
        return Segments.empty()
    k = jit.kernels("refine", len(f))
    if k is not None and isinstance(corner_normals, CornerNormals) and d.label is not None:
        p, normal, keys, front = k.contour_pieces(
            mesh.vertices, f, faces, d.values, d.label, corner_normals.table, mesh.face_edges, mesh.edge_halfedges,
            len(mesh.edges), np.asarray(camera.eye, np.float64), bool(camera.ortho),
            np.asarray(camera.forward, np.float64), 2 * mesh.area_epsilon)
        return Segments(p, normal, np.full(len(faces), TYPE_CODE["contour"], np.int8), faces,
                        f[faces], keys, front, np.full(len(faces), -1, np.int64))
    sf = d.side_of(faces)                                   # (K, 3)
    ch = sf != np.roll(sf, -1, axis=1)                      # edge k = (corner k, corner k+1)
    x = mesh.vertices[f[faces]]                             # (K, 3, 3): only where needed
    rows = np.arange(len(faces))
    # the two changing edges of each face, in order
    k_first = np.argmax(ch, axis=1)
    k_second = 2 - np.argmax(ch[:, ::-1], axis=1)
    ends = []
    for k in (k_first, k_second):
        i, j = k, (k + 1) % 3
        vi, vj = f[faces, i], f[faces, j]
        swap = vi > vj                                      # canonical direction: lower id first
        a = np.where(swap, j, i)
        b = np.where(swap, i, j)
        da, db = d.at((faces, a)), d.at((faces, b))
        t = da / (da - db)                                  # signs differ: |da - db| >= |db| > 0
        xa, xb = x[rows, a], x[rows, b]
        na, nb = corner_normals[faces, a], corner_normals[faces, b]
        pt = xa + t[:, None] * (xb - xa)
        nrm = na + t[:, None] * (nb - na)
        edge = mesh.face_edges[faces, k]
        ends.append((pt, nrm, edge, k))
    keys = []
    for _, _, edge, k in ends:
        own = len(mesh.edges) + 3 * faces + k               # crease edge: the far side differs
        keys.append(np.where(_smooth_edge_mask(mesh, corner_normals, edge), edge, own))
    p = np.stack([ends[0][0], ends[1][0]], axis=1)
    normal = np.stack([ends[0][1], ends[1][1]], axis=1)
    view = camera.view_vectors(x.mean(axis=1))  # the contour faces' centres
    front = _dot3(mesh.normals_of(faces), view) > 0
    return Segments(p, normal, np.full(len(faces), TYPE_CODE["contour"], np.int8), faces,
                    f[faces], np.stack(keys, axis=1), front, np.full(len(faces), -1, np.int64))


def _smooth_edge_mask(mesh: Mesh, corner_normals: np.ndarray, edges: np.ndarray | None = None) -> np.ndarray:
    """(E,) True where both faces of a two-face edge use the same corner normals on it
    (or (len(edges),) for the given edge ids)."""
    h = mesh.edge_halfedges if edges is None else mesh.edge_halfedges[edges]
    two = h[:, 1] >= 0
    h0, h1 = h[:, 0], np.where(two, h[:, 1], h[:, 0])
    flat = mesh.faces.reshape(-1)

    def nxt(hh):  # the half-edge's end corner
        return hh - hh % 3 + (hh % 3 + 1) % 3

    a0, b0 = h0, nxt(h0)
    same_dir = flat[h1] == flat[a0]
    a1 = np.where(same_dir, h1, nxt(h1))
    b1 = np.where(same_dir, nxt(h1), h1)
    if isinstance(corner_normals, CornerNormals):  # same group: same normal, no need to look
        lab = corner_normals.label.reshape(-1)
        same_a, same_b = lab[a0] == lab[a1], lab[b0] == lab[b1]
        rest = np.flatnonzero(two & ~(same_a & same_b))
        if len(rest):
            cr = corner_normals.corners
            same_a[rest] = np.all(cr(a0[rest]) == cr(a1[rest]), axis=1)
            same_b[rest] = np.all(cr(b0[rest]) == cr(b1[rest]), axis=1)
        return two & same_a & same_b
    cn = np.asarray(corner_normals).reshape(-1, 3)
    return two & np.all(cn[a0] == cn[a1], axis=1) & np.all(cn[b0] == cn[b1], axis=1)


def silhouette_edges(mesh: Mesh, camera: Camera, edges: np.ndarray | None = None) -> np.ndarray:
    """Ids of two-face edges between a front-facing and a back-facing face (among ``edges``
    when given). Edges of three or more faces are creases, never silhouettes: which two of
    their faces would decide depends on face order."""
    ef = mesh.edge_faces if edges is None else mesh.faces_of_edges(edges)
    f0, f1 = ef[:, 0], ef[:, 1]
    two = (mesh.edge_face_count if edges is None else mesh.edge_face_count[edges]) == 2
    f1 = np.where(two, f1, f0)
    if edges is None:
        front = face_front(mesh, camera)
        a, b = front[f0], front[f1]
    else:
        both = face_front(mesh, camera, np.concatenate([f0, f1]))
        a, b = both[:len(f0)], both[len(f0):]
    flipped = mesh._winding_flipped if edges is None else mesh._winding_flipped[edges]
    b = np.where(flipped, -b, b)  # a winding flip turns the far face's sign around
    hit = np.flatnonzero(two & (a * b < 0))
    return hit if edges is None else edges[hit]


def edge_segments(mesh: Mesh, edges: np.ndarray, kind: str, camera: Camera) -> Segments:
    """Mesh edges as segments of type ``kind``; keys are vertex ids, offset per type."""
    e = mesh.edges[edges]
    p = mesh.vertices[e]
    ef = mesh.faces_of_edges(edges)
    f0, f1 = ef[:, 0], ef[:, 1]
    n0 = mesh.normals_of(f0)
    n = n0 + np.where((f1 >= 0)[:, None], mesh.normals_of(np.maximum(f1, 0)), 0)
    length = np.linalg.norm(n, axis=1, keepdims=True)
    n = np.where(length > 0, n / np.where(length > 0, length, 1), n0)
    code = TYPE_CODE[kind]
    verts = np.concatenate([e, np.full((len(e), 1), -1)], axis=1)
    keys = e + (code + 1) * (1 << 40)  # disjoint from contour keys and other types
    front = face_front(mesh, camera, f0) > 0
    return Segments(p, np.stack([n, n], axis=1), np.full(len(e), code, np.int8), f0, verts, keys,
                    front, f1)
