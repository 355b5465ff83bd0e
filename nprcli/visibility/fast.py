"""Cheaper visibility than one ray per elementary segment.

``zbuffer_qi``: compare each elementary segment's midpoint depth with the G-buffer. A point on a
contour lies exactly on the silhouette, so the pixel under it sees either the surface just
inside (nearer than the contour point by up to sqrt(2 R px) — far more than any sensible
tolerance) or whatever lies beyond. The test therefore takes the *farthest* depth in a small
window around the pixel: the point is visible when some pixel near it sees at least as far as
the point (minus a tolerance). That is right for contours (the outside pixels see past them)
and for points on the surface (creases, boundaries); it errs only within ``window`` px of an
occluder's outline. Gives QI 0/1 (the first layer only), no rays beyond the G-buffer.

``appel_qi``: Appel's algorithm. One ray for the first elementary segment of every chain, then
the QI is carried along the chain: at an image crossing with an occluding curve (contour,
silhouette, boundary) that is nearer than the chain there, QI goes up by one when the chain
moves to the side where the occluder's surface lies and down by one when it leaves it. The
side of a contour's surface is opposite its projected normal (the normal at a contour is
perpendicular to the view and points away from the surface); an edge's surface lies on the
side of its face's third vertex. Breaks the crossings do not explain (cusps: the sign needs the
radial curvature; T-junctions, crossings at polyline vertices, near-equal depths, crossings of
other solids' surfaces) get a ray of their own, and a verification ray every K segments
stops any error from spreading further.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from nprcli.lines.features import TYPE_CODE
from nprcli.visibility.elementary import (
    _qi_on_pieces,
    hide_coincident,
    piece_start_points,
    point_on_piece,
    refine_transitions,
    self_radius,
    sheet_faces,
)

OCCLUDER_CODES = (TYPE_CODE["contour"], TYPE_CODE["silhouette"], TYPE_CODE["boundary"])
ZBUFFER_TOL = 2e-3        # depth tolerance, fraction of the scene diagonal
ZBUFFER_WINDOW = 1        # half-width of the window (1 = 3x3)
APPEL_VERIFY = 16         # a verification ray every this many segments along a chain
DEPTH_EPS = 1e-5          # crossings with depths closer than this (x diagonal) are uncertain
SELF_MARGIN = 1.5         # crossings nearer than this many self radii are left to a ray
U_END = 1e-7              # crossing this close to a piece end is at a polyline vertex


@dataclass
class FastQI:
    """qi: (E,) int32 per elementary segment; rays: ray casts (each re-cast past a surface counts,
    like stats rays_visibility; the G-buffer's rays
    are in gbuffer_rays); corrections: verification rays that disagreed with propagation;
    forced: rays cast at breaks the crossings do not explain (Appel)."""

    qi: np.ndarray
    rays: int = 0
    gbuffer_rays: int = 0
    seconds: float = 0.0
    corrections: int = 0
    forced: int = 0
    events: int = 0
    elementary: object = None   # the refined segments when refine=True
    detail: dict = None         # Appel: why rays were cast (first, unsure, cusp_runs, ...)


def midpoints(pipe):
    """(xy (E, 2), depth (E,)) of each elementary segment's ray point."""
    proj, el = pipe.projected, pipe.elementary
    start = piece_start_points(proj, el.mid_piece)
    a, b = proj.xy[start], proj.xy[start + 1]
    xy = a + el.mid_t[:, None] * (b - a)
    _, _, depth = point_on_piece(proj, el.mid_piece, el.mid_t, pipe.camera.ortho)
    return xy, depth


def zbuffer_qi(pipe, tol: float = ZBUFFER_TOL, window: int = ZBUFFER_WINDOW, sample: str = "max") -> FastQI:
    """QI 0/1 from the G-buffer depth. sample: "max" (farthest depth in the window, see the
    module notes), "min" (nearest) or "pixel" (the pixel under the point only)."""
    gb = pipe.gbuffer
    rays_before = pipe.stats.counts.get("rays_gbuffer", 0)
    t0 = time.perf_counter()
    xy, z = midpoints(pipe)
    h, w = gb.depth.shape
    ss = max(1, int(round(h / pipe.camera.height)))
    col = np.floor(xy[:, 0] * ss).astype(np.int64)
    row = np.floor(xy[:, 1] * ss).astype(np.int64)
    r = 0 if sample == "pixel" else int(window) * ss
    depth = np.pad(gb.depth, r, constant_values=np.inf)   # outside the image: nothing in front
    col = np.clip(col, 0, w - 1) + r   # the window of a point off the image reaches the padding
    row = np.clip(row, 0, h - 1) + r
    best = np.full(len(z), -np.inf if sample != "min" else np.inf)
    for di in range(-r, r + 1):
        for dj in range(-r, r + 1):
            d = depth[row + di, col + dj]
            best = np.minimum(best, d) if sample == "min" else np.maximum(best, d)
    hidden = best < z - tol * pipe.mesh.diagonal
    qi = hidden.astype(np.int32)
    qi = hide_coincident(pipe.projected, pipe.elementary, qi, pipe.camera.ortho, pipe.split.coincident)
    return FastQI(qi, 0, rays_before if rays_before else h * w, time.perf_counter() - t0)


# --- Appel ------------------------------------------------------------------------------
def crossing_events(pipe, tol: float | None = None):
    """Image crossings of every piece with the others, seen from the crossed piece.

    Returns a dict of arrays per event: piece, chain, u (chain parameter), delta (-1, 0, +1:
    what passing this crossing does to the piece's QI) and uncertain (decide by a ray)."""
    from nprcli.visibility.elementary import chain_neighbours
    from nprcli.visibility.sweep import find_intersections

    proj, seg, cam = pipe.projected, pipe.segments, pipe.camera
    pl = proj.lines
    start, chain, local = proj.piece_arrays()
    a, b = proj.xy[start], proj.xy[start + 1]
    counts = np.diff(pl.offsets) - 1
    closed = pl.closed

    if tol is None:  # the split stage's crossings: the sweep runs once per render
        ii, jj, ti, tj = pipe.split.crossings
    else:
        ii, jj, ti, tj = find_intersections(a, b, tol, skip=chain_neighbours(proj))
    p = np.concatenate([ii, jj])
    o = np.concatenate([jj, ii])
    tp = np.concatenate([ti, tj])
    to = np.concatenate([tj, ti])
    n = len(p)
    if n == 0:
        z = np.zeros(0, np.int64)
        return dict(piece=z, chain=z, u=np.zeros(0), delta=z, uncertain=np.zeros(0, bool))
    u = local[p] + tp
    uo = local[o] + to
    uo = np.where(closed[chain[o]] & (uo >= counts[chain[o]] - 1e-12), 0.0, uo)
    # one event per (crossed chain, u, occluding chain, occluder u): a crossing at a polyline
    # vertex is reported by both pieces on either side
    key = np.stack([chain[p], np.round(u * 1e6), chain[o], np.round(uo * 1e6)], 1)
    _, first = np.unique(key, axis=0, return_index=True)
    first = np.sort(first)
    p, o, tp, to, u, uo = p[first], o[first], tp[first], to[first], u[first], uo[first]

    xp, _, zp = point_on_piece(proj, p, tp, cam.ortho)
    xo, no, zo = point_on_piece(proj, o, to, cam.ortho)
    eps = DEPTH_EPS * pipe.mesh.diagonal
    occ_kind = np.isin(pl.kind[chain[o]], OCCLUDER_CODES)
    in_front = occ_kind & (zo < zp - eps)
    uncertain = occ_kind & (np.abs(zo - zp) <= eps)
    # the ray ignores the point's own sheet within self_radius (a grazing contour): an occluder
    # that close, on the same object, may or may not count
    rp = seg.verts[pl.piece_seg[p]]
    radius = np.where(sheet_faces(pipe.surface, seg, pl.piece_seg[p], xp, cam) >= 0,
                      self_radius(pipe.surface, rp), 0.0)
    fo = pipe.surface.face_object
    same_obj = fo[seg.face[pl.piece_seg[p]]] == fo[seg.face[pl.piece_seg[o]]]
    uncertain |= in_front & same_obj & (np.linalg.norm(xp - xo, axis=1) < SELF_MARGIN * radius)

    d = b[p] - a[p]
    od = b[o] - a[o]
    sin = _cross(od, d) / np.maximum(np.hypot(*od.T) * np.hypot(*d.T), 1e-300)
    # which side of the occluding curve its surface lies on, in the image
    side = np.zeros((len(o), 2))
    rows = pl.piece_seg[o]
    is_contour = seg.kind[rows] == TYPE_CODE["contour"]
    if is_contour.any():
        k = np.flatnonzero(is_contour)
        nn = no[k] / np.maximum(np.linalg.norm(no[k], axis=1, keepdims=True), 1e-300)
        h = 1e-4 * pipe.mesh.diagonal
        outward = cam.project(xo[k] + h * nn)[0] - cam.project(xo[k])[0]
        # the fold's sheets lie opposite the normal where the radial curvature is positive
        # (a convex rim), along it where negative (the hidden side of a cusp)
        kr = radial_curvature_sign(pipe, seg.face[rows[k]], xo[k])
        side[k] = np.where((kr < 0)[:, None], outward, -outward)
    if (~is_contour).any():
        k = np.flatnonzero(~is_contour)
        mesh = pipe.surface
        fv = mesh.faces[seg.face[rows[k]]]
        ev = seg.verts[rows[k], :2]
        third = fv[np.arange(len(k)), np.argmax((fv != ev[:, :1]) & (fv != ev[:, 1:2]), axis=1)]
        side[k] = cam.project(mesh.vertices[third])[0] - proj.xy[start[o[k]]]
    surf = np.sign(_cross(od, side))
    move = np.sign(sin)
    # a fold (contour, mesh silhouette) brings two sheets in front, a boundary one
    step = np.where(pl.kind[chain[o]] == TYPE_CODE["boundary"], 1, 2)
    delta = np.where(in_front, np.where(surf == move, step, -step), 0).astype(np.int64)
    # grazing (collinear, tangent), at a vertex of either curve, at an occluder's open end,
    # or the surface side undecidable: let a ray decide
    at_vertex = (tp < U_END) | (tp > 1 - U_END)
    occ_end = (~closed[chain[o]]) & ((uo < U_END) | (uo > counts[chain[o]] - U_END))
    uncertain |= in_front & ((np.abs(sin) < 1e-6) | at_vertex | occ_end | (surf == 0))
    delta[uncertain] = 0
    return dict(piece=p, chain=chain[p], u=u, delta=delta, uncertain=uncertain)


def radial_curvature_sign(pipe, faces: np.ndarray, x: np.ndarray) -> np.ndarray:
    """(N,) sign of the normal's turn along the view direction at contour points x in faces:
    d n / d v · v with v the view ray direction, from the linear interpolation of the corner
    normals across the face. +1 on a convex rim (sphere), -1 where the contour is locally
    hidden by its own surface."""
    mesh, cn = pipe.surface, pipe.surface_normals
    tri = mesh.vertices[mesh.faces[faces]]
    nrm = cn[faces]
    cam = pipe.camera
    v = np.broadcast_to(cam.forward, x.shape) if cam.ortho else x - cam.eye
    v = v / np.maximum(np.linalg.norm(v, axis=1, keepdims=True), 1e-300)
    e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    # v in the face plane as a e1 + b e2 (least squares)
    g11, g12, g22 = (e1 * e1).sum(1), (e1 * e2).sum(1), (e2 * e2).sum(1)
    r1, r2 = (v * e1).sum(1), (v * e2).sum(1)
    det = g11 * g22 - g12 * g12
    det = np.where(np.abs(det) > 1e-300, det, 1e-300)
    a = (r1 * g22 - r2 * g12) / det
    b = (r2 * g11 - r1 * g12) / det
    dn = a[:, None] * (nrm[:, 1] - nrm[:, 0]) + b[:, None] * (nrm[:, 2] - nrm[:, 0])
    return np.sign((dn * v).sum(1))


def _cross(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def appel_qi(pipe, verify_every: int = APPEL_VERIFY, refine: bool = False) -> FastQI:
    """Appel's QI propagation along chains (see the module notes). verify_every: a ray every
    K segments along a chain (0 = only the forced ones). refine: also bisect QI changes near
    cusps like the ray stage does (``FastQI.elementary`` gets the refined segments)."""
    proj, seg, el, cam = pipe.projected, pipe.segments, pipe.elementary, pipe.camera
    caster = pipe.ray_caster
    t0 = time.perf_counter()
    ne = len(el.chain)
    if ne == 0:
        return FastQI(np.zeros(0, np.int32), elementary=el)
    ev = crossing_events(pipe)
    po = proj.lines.piece_offsets()
    s_key = po[el.chain] + el.u0
    e_key = po[ev["chain"]] + ev["u"]
    idx = np.clip(np.searchsorted(s_key, e_key - 1e-7, side="left"), 0, ne - 1)
    matched = (el.chain[idx] == ev["chain"]) & (np.abs(s_key[idx] - e_key) < 1e-6)
    idx = idx[matched]
    delta = np.zeros(ne, np.int64)
    np.add.at(delta, idx, ev["delta"][matched])
    explained = np.zeros(ne, bool)
    explained[idx] = True
    unsure = np.zeros(ne, bool)
    unsure[idx[ev["uncertain"][matched]]] = True
    first = np.concatenate([[True], el.chain[1:] != el.chain[:-1]])
    # cusp candidates: runs of segments starting at non-exact breaks (every vertex around a
    # front/back flip of the carrying faces). One ray for the run's last segment; only where
    # that differs from the QI carried into the run do its inner segments get rays too.
    cand = ~el.exact0 & ~first
    nxt_cand = np.concatenate([cand[1:] & ~first[1:], [False]])
    run_last = cand & ~nxt_cand
    inner = cand & ~run_last
    forced = first | unsure | (~explained & el.exact0) | run_last
    pos = np.arange(ne)
    last_forced = np.maximum.accumulate(np.where(forced, pos, 0))
    since = pos - last_forced
    verify = (~forced) & (~inner) & (since % verify_every == 0) if verify_every else np.zeros(ne, bool)
    ray = forced | verify
    before = caster.rays_cast
    qr = np.zeros(ne, np.int64)

    def cast(sel):
        idx = np.flatnonzero(sel)
        qr[idx] = _qi_on_pieces(proj, seg, el.mid_piece[idx], el.mid_t[idx], caster, cam)

    cast(ray)
    csum = np.cumsum(delta)

    def propagate(anchor):
        last = np.maximum.accumulate(np.where(anchor, pos, 0))
        return qr[last] + csum - csum[last]

    qi = propagate(ray)
    # runs whose last ray disagrees with the QI carried in: ray every inner segment
    k = np.flatnonzero(run_last)
    start_k = k.copy()
    while True:                                        # walk back over inner segments
        prev_inner = (start_k > 0) & inner[np.maximum(start_k - 1, 0)]
        if not prev_inner.any():
            break
        start_k = np.where(prev_inner, start_k - 1, start_k)
    carried = propagate(ray)[np.maximum(start_k - 1, 0)]
    changed = k[(qr[k] != carried) & (start_k > 0)]
    fill = np.zeros(ne, bool)
    for a, b in zip(start_k[np.isin(k, changed)], changed):
        fill[a:b] = True
    cast(fill)
    ray |= fill
    qi = propagate(ray)
    rays = caster.rays_cast - before
    # verification: what propagation from the previous ray predicted there
    v = np.flatnonzero(verify)
    prev = np.maximum.accumulate(np.where(ray, pos, 0))[np.maximum(v - 1, 0)]
    predicted = qr[prev] + csum[v] - csum[prev]
    corrections = int(np.sum(predicted != qr[v]))
    detail = dict(first=int(first.sum()), unsure=int((unsure & ~first).sum()), cusp_runs=int(run_last.sum()),
                cusp_filled=int(fill.sum()), unexplained=int((~explained & el.exact0 & ~first).sum()),
                verify=int(verify.sum()))
    qi = np.maximum(qi, 0).astype(np.int32)
    qi = hide_coincident(proj, el, qi, cam.ortho, pipe.split.coincident)
    out_el = el
    if refine:
        b2 = caster.rays_cast
        out_el, _, qi = refine_transitions(proj, seg, el, qi, caster, cam)
        rays += caster.rays_cast - b2
    return FastQI(qi, int(rays), 0, time.perf_counter() - t0, corrections, int(ray.sum() - verify.sum()),
                  int(len(ev["u"])), out_el, detail)


# --- comparison ---------------------------------------------------------------------------
def segment_lengths(proj, el) -> np.ndarray:
    """(E,) image length of each elementary segment."""
    start, chain, local = proj.piece_arrays()
    plen = np.hypot(*(proj.xy[start + 1] - proj.xy[start]).T)
    cum = np.concatenate([[0.0], np.cumsum(plen)])
    po = proj.lines.piece_offsets()
    counts = np.diff(proj.lines.offsets) - 1

    def arc(c, u):
        k = np.clip(np.floor(u).astype(np.int64), 0, counts[c] - 1)
        g = po[c] + k
        return cum[g] + (u - k) * plen[g]

    return np.maximum(arc(el.chain, el.u1) - arc(el.chain, el.u0), 0.0)


def mislabelled_fraction(pipe, qi: np.ndarray, reference: np.ndarray, hidden_only: bool = True) -> float:
    """Image-length fraction of elementary segments labelled differently from ``reference``
    (visible/hidden when hidden_only, else exact QI)."""
    lengths = segment_lengths(pipe.projected, pipe.elementary)
    if hidden_only:
        wrong = (qi > 0) != (reference > 0)
    else:
        wrong = qi != reference
    total = lengths.sum()
    return float(lengths[wrong].sum() / total) if total > 0 else 0.0
