"""Ridges and valleys (Ohtake et al. 2004; as drawn in rtsc): lines of curvature extrema.

A ridge is where the larger principal curvature k1 is a maximum along its own direction d1:
e1 = D_d1 k1 = C111 crosses zero, decreasing along d1, where k1 is large (k1 > threshold and
k1 > |k2|). A valley is the same for -k2 along d2 (e2 = -C222). View-independent.

Principal directions have no sign, so e flips with them: on each edge the higher vertex's
direction is flipped to agree with the lower vertex's before looking for a sign change (the two
faces of an edge agree bit for bit and the edge id is the chaining key). A triangle whose three
directions cannot be made to agree (an umbilic inside) gets an odd number of crossings and no
segment.

Noise: thresholds are relative to the mesh's typical curvature (``Curvature.typical``); a chain
must reach ``threshold`` somewhere and continues, clipped, down to ``hysteresis`` times it; chains
shorter than ``min_length`` (fraction of the diagonal, or ``min_length_px`` with a camera) go.
"""

from __future__ import annotations

import numpy as np

from nprcli.camera import Camera
from nprcli.lines.features import Segments, face_front
from nprcli.lines.suggestive import build_segments, drop_weak_chains, edge_crossings
from nprcli.mesh.curvature import Curvature
from nprcli.mesh.mesh import Mesh, face_cross

RV_THRESHOLD = 4.0       # a chain must reach |k| >= RV_THRESHOLD * typical curvature
RV_HYSTERESIS = 0.5      # ... and continues down to this fraction of it
RV_MIN_LENGTH = 0.04     # chains shorter than this fraction of the diagonal are noise
RV_MIN_CURVATURE = 10.0  # ... and |k| >= this / diagonal (radius under a tenth of the model):
                         # a CAD part's median curvature is its flat faces' noise


def _dot(a, b):
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def ridge_valley_segments(mesh: Mesh, curv: Curvature, threshold: float = RV_THRESHOLD,
                          kind: str = "ridge", hysteresis: float = RV_HYSTERESIS,
                          min_length: float = RV_MIN_LENGTH, camera: Camera | None = None,
                          min_length_px: float | None = None, scale: float | None = None) -> Segments:
    """Ridge (kind="ridge") or valley (kind="valley") segments.

    threshold: in units of ``scale`` (default ``curv.typical()``, and then never below
    RV_MIN_CURVATURE / diagonal); min_length: fraction of the
    diagonal (world), or min_length_px in the image when a camera is given. Without a camera
    ``front`` is True everywhere (set it per view with :func:`with_front`).
    """
    if kind not in ("ridge", "valley"):
        raise ValueError(f"kind must be 'ridge' or 'valley', not {kind!r}")
    if len(mesh.faces) == 0:
        return Segments.empty()
    if kind == "ridge":
        k, other, d, e = curv.k1, curv.k2, curv.d1, curv.dcurv[:, 0]
    else:
        k, other, d, e = -curv.k2, -curv.k1, curv.d2, -curv.dcurv[:, 3]
    thr = threshold * (scale if scale is not None else curv.typical())
    thr = max(thr, RV_MIN_CURVATURE / mesh.diagonal) if scale is None else thr

    ed = mesh.edges
    orient = np.where(_dot(d[ed[:, 0]], d[ed[:, 1]]) < 0, -1.0, 1.0)
    cross, t, _ = edge_crossings(mesh, e, orient)
    # cheap pre-filter: an edge whose two ends are both weak can carry no line
    strong = np.maximum(k[ed[:, 0]], k[ed[:, 1]]) > hysteresis * thr
    cross &= strong

    fc = cross[mesh.face_edges]
    faces = np.flatnonzero(fc.sum(1) == 2)
    if len(faces) == 0:
        return Segments.empty()
    # a maximum, not a minimum: e decreases along d (with d oriented to agree with corner 0)
    f = mesh.faces[faces]
    dj = d[f]                                                 # (S, 3, 3)
    sgn = np.where(_dot(dj, dj[:, :1]) < 0, -1.0, 1.0)        # (S, 3)
    ej = e[f] * sgn
    x = mesh.vertices[f]
    edge_opp = x[:, [2, 0, 1]] - x[:, [1, 2, 0]]              # p_{j+2} - p_{j+1}
    n = face_cross(mesh.vertices, mesh.faces[faces])          # 2A * unit normal
    grad_dir = np.cross(n[:, None, :], edge_opp)              # (2A)^2 grad(lambda_j)
    g = (ej[..., None] * grad_dir).sum(1)
    dmean = (sgn[..., None] * dj).sum(1)
    maximum = _dot(g, dmean) < 0
    faces = faces[maximum]
    ch = fc[faces]
    slots = np.stack([np.argmax(ch, axis=1), 2 - np.argmax(ch[:, ::-1], axis=1)], axis=1)

    dominant = k - np.abs(other)                              # k1 > |k2| (ridge), -k2 > |k1| (valley)
    seg, score = build_segments(mesh, faces, slots, t, curv.normal, kind,
                                [k - hysteresis * thr, dominant], camera, k - thr)
    if camera is not None and min_length_px is not None:
        return drop_weak_chains(seg, min_length_px, camera, score)
    return drop_weak_chains(seg, min_length * mesh.diagonal, None, score)


def with_front(seg: Segments, mesh: Mesh, camera: Camera) -> Segments:
    """The same segments with ``front`` set for this view (for view-independent lines cached
    across frames)."""
    front = face_front(mesh, camera, seg.face) > 0 if len(seg) else np.zeros(0, bool)
    return Segments(seg.p, seg.normal, seg.kind, seg.face, seg.verts, seg.keys, front, seg.face2)
