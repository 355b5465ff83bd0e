"""Suggestive contours (DeCarlo, Finkelstein, Rusinkiewicz & Santella 2003).

The suggestive contour generator is where the radial curvature kr = II(w, w) / |w|^2 is zero
and increasing toward the viewer, D_w kr > 0, with w the view vector projected onto the tangent
plane: there n·v has a local minimum along w, a contour "almost" forms. Per vertex we evaluate
kr sin^2(theta) (same sign, no blow-up where the view is head-on) and, from the derivative
tensor C of :mod:`nprcli.curvature`,

    D_w kr = C(w, w, w) / |w|^2 - 2 (n·v) tau_r^2,   tau_r = (k2 - k1) u v / |w|^2

(unit view vector, (u, v) its components along d1, d2; the second term is 2 K cos(theta) on
the zero set). Zero crossings are found on mesh edges, computed from the lower vertex id, so
the two faces of an edge give the same point and the edge id is the chaining key; each triangle
has 0 or 2 crossings under the sign rule s = [kr >= 0].

Noise filters (a scan has kr zero crossings everywhere): the strength D_w kr / |w| (the
derivative along the unit direction, 1/length^2) must exceed ``threshold`` times the mesh's
typical curvature squared; n·v must exceed ``cos_min`` (near the contour the zero set is
unstable, and there the contour is drawn anyway); chains shorter than ``min_length_px`` go.
Segments are clipped where a test changes sign along them, not dropped whole.
"""

from __future__ import annotations

import numpy as np

from nprcli.camera import Camera
from nprcli.lines.chains import edge_chains
from nprcli.lines.features import TYPE_CODE, Segments, _dot3
from nprcli.mesh.curvature import Curvature
from nprcli.mesh.mesh import Mesh

SC_THRESHOLD = 3.0        # a chain must reach D_w kr / |w| >= SC_THRESHOLD * typical_curvature^2
SC_COS_MIN = 0.15         # n·v at the line (unit view vector): away from the contour
SC_MIN_LENGTH_PX = 20.0   # chains shorter than this in the image are noise
SC_HYSTERESIS = 0.25      # a chain reaching the threshold continues down to this fraction of it


def _unit_rows(v: np.ndarray) -> np.ndarray:
    n = np.sqrt(_dot3(v, v))
    return v / np.where(n > 0, n, 1.0)[..., None]


def edge_crossings(mesh: Mesh, val: np.ndarray, orient: np.ndarray | None = None):
    """Zero crossings of a per-vertex scalar on every mesh edge.

    val (V,); orient (E,) optional +-1: the value at the edge's higher vertex is multiplied by
    it (a direction-dependent quantity whose direction field was flipped to agree with the
    lower vertex). Returns (crossing (E,) bool, t (E,) parameter from the lower vertex, b' (E,)
    the oriented higher value). Sign rule s = [value >= 0].
    """
    e = mesh.edges                       # sorted rows: e[:, 0] is the lower id
    va, vb = val[e[:, 0]], val[e[:, 1]]
    if orient is not None:
        vb = vb * orient
    cross = (va >= 0) != (vb >= 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(cross, va / (va - vb), 0.0)
    cross &= np.isfinite(t)
    return cross, np.clip(t, 0.0, 1.0), vb


def face_segments_from_edges(mesh: Mesh, cross: np.ndarray, face_ok: np.ndarray | None = None):
    """Faces with exactly two crossing edges, and those two face-edge slots (F', ), (F', 2)."""
    fc = cross[mesh.face_edges]                              # (F, 3)
    two = fc.sum(1) == 2
    if face_ok is not None:
        two &= face_ok
    faces = np.flatnonzero(two)
    ch = fc[faces]
    k0 = np.argmax(ch, axis=1)
    k1 = 2 - np.argmax(ch[:, ::-1], axis=1)
    return faces, np.stack([k0, k1], axis=1)


def _lerp_edge(mesh: Mesh, field: np.ndarray, t: np.ndarray, edges: np.ndarray,
               orient: np.ndarray | None = None) -> np.ndarray:
    """field (V, ...) interpolated on the given edges at parameter t from the lower vertex."""
    e = mesh.edges[edges]
    a, b = field[e[:, 0]], field[e[:, 1]]
    if orient is not None:
        b = b * orient[edges].reshape((-1,) + (1,) * (field.ndim - 1))
    tt = t[edges].reshape((-1,) + (1,) * (field.ndim - 1))
    return a + tt * (b - a)


def build_segments(mesh: Mesh, faces: np.ndarray, slots: np.ndarray, t: np.ndarray,
                   normals: np.ndarray, kind: str, tests: list[np.ndarray],
                   camera: Camera | None, score: np.ndarray | None = None):
    """Segments across ``faces`` between the crossings on their two ``slots`` edges.

    tests: per-vertex fields, interpolated to each endpoint along its edge; each must be > 0 for
    the line to be kept; where one changes sign along a segment it is clipped there (the new
    end gets a key of its own, E + face). score: a per-vertex field whose larger endpoint value
    is returned per segment. Returns (Segments (keys: edge ids), score (S,) or None)."""
    if len(faces) == 0:
        return Segments.empty(), np.zeros(0)
    edges = mesh.face_edges[faces[:, None], slots]             # (S, 2)
    flat = edges.reshape(-1)
    p = _lerp_edge(mesh, mesh.vertices, t, flat).reshape(-1, 2, 3)
    nrm = _unit_rows(_lerp_edge(mesh, normals, t, flat)).reshape(-1, 2, 3)
    keys = edges.astype(np.int64).copy()
    keep = np.ones(len(faces), bool)
    n_edges = len(mesh.edges)
    for field in tests:
        g = _lerp_edge(mesh, field, t, flat).reshape(-1, 2)
        ok0, ok1 = g[:, 0] > 0, g[:, 1] > 0
        keep &= ok0 | ok1
        clip = ok0 != ok1
        if clip.any():
            with np.errstate(divide="ignore", invalid="ignore"):
                s = np.clip(g[clip, 0] / (g[clip, 0] - g[clip, 1]), 0.0, 1.0)
            s = np.where(np.isfinite(s), s, 0.5)
            pc = p[clip]
            nc = nrm[clip]
            new_p = pc[:, 0] + s[:, None] * (pc[:, 1] - pc[:, 0])
            new_n = _unit_rows(nc[:, 0] + s[:, None] * (nc[:, 1] - nc[:, 0]))
            bad_end = np.where(ok0[clip], 1, 0)                  # the failing end moves
            idx = np.flatnonzero(clip)
            p[idx, bad_end] = new_p
            nrm[idx, bad_end] = new_n
            keys[idx, bad_end] = n_edges + faces[idx]
            # later tests are evaluated on the original endpoints: a second clip on the same
            # end simply moves it again, toward the other end; good enough for filters
    sel = np.flatnonzero(keep)
    seg_score = None
    if score is not None:
        seg_score = _lerp_edge(mesh, score, t, flat).reshape(-1, 2).max(axis=1)[sel]
    faces = faces[sel]
    f = mesh.faces[faces]
    if camera is not None:
        front = _dot3(mesh.normals_of(faces), camera.view_vectors(mesh.face_centers[faces])) > 0
    else:
        front = np.ones(len(faces), bool)
    return Segments(p[sel], nrm[sel], np.full(len(sel), TYPE_CODE[kind], np.int8), faces, f,
                    keys[sel], front, np.full(len(faces), -1, np.int64)), seg_score


def drop_weak_chains(seg: Segments, min_length: float, camera: Camera | None = None,
                     score: np.ndarray | None = None) -> Segments:
    """Remove chains (segments joined through shared keys) shorter than ``min_length`` (pixels
    when a camera is given, world units otherwise) and, with ``score`` (S,), chains whose best
    segment scores <= 0 (hysteresis: a strong line keeps its weaker continuation)."""
    if len(seg) == 0 or (min_length <= 0 and score is None):
        return seg
    label = edge_chains(seg.keys)
    if camera is not None:
        xy, depth = camera.project(seg.p)
        ln = np.sqrt(((xy[:, 1] - xy[:, 0]) ** 2).sum(1))
        ln = np.where(np.isfinite(ln), ln, 0.0)
    else:
        ln = np.sqrt(((seg.p[:, 1] - seg.p[:, 0]) ** 2).sum(1))
    total = np.bincount(label, weights=ln)
    good = total >= min_length
    if score is not None:
        best = np.full(len(total), -np.inf)
        np.maximum.at(best, label, score)
        good &= best > 0
    return seg.take(np.flatnonzero(good[label]))


def radial_curvature(curv: Curvature, view: np.ndarray):
    """Per vertex, for unit view vectors (V, 3): (kr sin^2 theta, D_w kr, sin theta, cos theta)
    with D_w kr for the projected unit view vector w (|w| = sin theta)."""
    u = _dot3(view, curv.d1)
    v = _dot3(view, curv.d2)
    c = _dot3(view, curv.normal)
    u2, v2 = u * u, v * v
    s2 = u2 + v2
    kr = curv.k1 * u2 + curv.k2 * v2
    C = curv.dcurv
    num = u2 * (u * C[:, 0] + 3 * v * C[:, 1]) + v2 * (3 * u * C[:, 2] + v * C[:, 3])
    inv = 1.0 / np.maximum(s2, 1e-12)
    tr = (curv.k2 - curv.k1) * u * v * inv
    dwkr = num * inv - 2.0 * c * tr * tr
    return kr, dwkr, np.sqrt(s2), c


def suggestive_segments(mesh: Mesh, curv: Curvature, camera: Camera, threshold: float = SC_THRESHOLD,
                        cos_min: float = SC_COS_MIN, min_length_px: float = SC_MIN_LENGTH_PX,
                        hysteresis: float = SC_HYSTERESIS, scale: float | None = None) -> Segments:
    """Suggestive contour segments (kind "suggestive") for this view.

    A line must reach strength D_w kr / |w| >= ``threshold`` * scale^2 somewhere along its chain
    (scale = ``curv.typical()``, the mesh's median curvature, unless given) and is kept, clipped,
    wherever it is above ``hysteresis`` times that; cos_min: minimum n·v (unit view vector) on
    the line; min_length_px: minimum chain length in the image.
    """
    if len(mesh.faces) == 0:
        return Segments.empty()
    view = _unit_rows(np.array(camera.view_vectors(mesh.vertices), np.float64))
    kr, dwkr, sin_t, cos_t = radial_curvature(curv, view)
    cross, t, _ = edge_crossings(mesh, kr)
    faces, slots = face_segments_from_edges(mesh, cross)
    k = threshold * (scale if scale is not None else curv.typical()) ** 2
    # D_w kr / |w| > h k  <=>  D_w kr - h k |w| > 0: no division where |w| -> 0
    strength = dwkr - hysteresis * k * sin_t
    score = dwkr - k * sin_t
    seg, seg_score = build_segments(mesh, faces, slots, t, curv.normal, "suggestive",
                                    [cos_t - cos_min, strength], camera, score)
    return drop_weak_chains(seg, min_length_px, camera, seg_score)
