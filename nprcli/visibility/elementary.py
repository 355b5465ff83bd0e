"""Splitting projected chains into elementary segments and giving each one QI by one ray.

Visibility along a curve can only change where, in the image, it passes behind another feature
curve (a 2D intersection), where it meets a boundary (a T-junction, also an intersection) or at
a cusp of a contour (where the carrying face turns from front- to back-facing). Between those
points it is constant, so one ray toward an interior point decides a whole elementary segment.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nprcli.lines.chains import Polylines
from nprcli.lines.features import TYPE_CODE, Segments
from nprcli.visibility.sweep import collinear_pairs, find_intersections

U_EPS = 1e-9  # chain-parameter tolerance when merging split points
COINCIDENT_PX = 1e-6  # pieces this close to one image line are the same drawn line
MAX_SPAN_PX = 4.0  # longest piece of curve one visibility ray decides
CUSP_RING = 1  # contour vertices this many pieces around a front/back flip get their own split
BISECT_STEPS = 10  # rays per visibility transition near a cusp (2^-10 of the span between rays)


@dataclass
class Projected:
    """Chains in the image. xy: (N, 2) pixels; depth: (N,) camera depth of each point."""

    lines: Polylines
    xy: np.ndarray
    depth: np.ndarray

    def piece_arrays(self):
        """(piece start point (P,), piece chain (P,), local piece index (P,))."""
        pl = self.lines
        counts = np.diff(pl.offsets) - 1
        chain = np.repeat(np.arange(len(pl)), counts)
        po = pl.piece_offsets()
        local = np.arange(len(chain)) - po[chain]
        return pl.offsets[chain] + local, chain, local


@dataclass
class Split:
    """Where chains break. chain, u, exact: (B,) break points (chain parameter; exact = an
    image intersection or a chain end, where visibility may change at once); crossings:
    (ii, jj, ti, tj) pieces that cross in the image and where; coincident: (i, j) piece pairs
    on one image line."""

    chain: np.ndarray
    u: np.ndarray
    exact: np.ndarray
    crossings: tuple
    coincident: tuple


@dataclass
class Elementary:
    """E elementary segments: chain (E,), u0/u1 (E,) chain parameters (piece index + t, where t is
    the image-space fraction along the piece), mid_piece (E,) global piece id and mid_t (E,)."""

    chain: np.ndarray
    u0: np.ndarray
    u1: np.ndarray
    mid_piece: np.ndarray
    mid_t: np.ndarray
    exact0: np.ndarray = None

    def take(self, idx) -> "Elementary":
        return Elementary(self.chain[idx], self.u0[idx], self.u1[idx], self.mid_piece[idx],
                          self.mid_t[idx], self.exact0[idx])


def surface_crossings(proj: Projected, seg: Segments, mesh, face_pairs: np.ndarray, ortho: bool):
    """Where pieces pass through another object's face (into or out of that solid): visibility
    changes there without any crossing in the image (the intersection curve only touches the
    contour there). face_pairs: (P, 2) intersecting faces. Returns (piece (K,), t (K,)), t the
    image-space fraction along the piece."""
    if len(face_pairs) == 0:
        return np.zeros(0, np.int64), np.zeros(0)
    pairs = np.concatenate([face_pairs, face_pairs[:, ::-1]])
    pairs = pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]
    start, chain, local = proj.piece_arrays()
    face = seg.face[proj.lines.piece_seg]
    face = np.where(proj.lines.kind[chain] == TYPE_CODE["intersection"], -1, face)  # they lie on both
    lo = np.searchsorted(pairs[:, 0], face, side="left")
    hi = np.searchsorted(pairs[:, 0], face, side="right")
    n = hi - lo
    piece = np.repeat(np.arange(len(face)), n)
    partner = pairs[np.repeat(lo, n) + (np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)), 1]
    p0, p1 = proj.lines.points[start[piece]], proj.lines.points[start[piece] + 1]
    tri = mesh.vertices[mesh.faces[partner]]
    nrm = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    h0 = np.einsum("ij,ij->i", p0 - tri[:, 0], nrm)
    h1 = np.einsum("ij,ij->i", p1 - tri[:, 0], nrm)
    cross = (h0 >= 0) != (h1 >= 0)
    t3 = np.where(cross, h0 / np.where(cross, h0 - h1, 1.0), -1.0)
    x = p0 + t3[:, None] * (p1 - p0)
    # inside the partner triangle (barycentric signs against its normal)
    inside = cross.copy()
    for k in range(3):
        a, b = tri[:, k], tri[:, (k + 1) % 3]
        inside &= np.einsum("ij,ij->i", np.cross(b - a, x - a), nrm) >= 0
    piece, t3 = piece[inside], t3[inside]
    if ortho:
        return piece, t3
    z0, z1 = proj.depth[start[piece]], proj.depth[start[piece] + 1]
    den = z0 * (1 - t3) + t3 * z1
    return piece, np.clip(np.where(den > 0, t3 * z1 / np.where(den > 0, den, 1), t3), 0.0, 1.0)


def chain_neighbours(proj: Projected):
    """skip(i, j) for the sweep: consecutive pieces of one chain meet at their shared point, so
    their "intersection" is no event; unless the chain folds back on itself along one image
    line (an edge-on face in perspective), where the overlap is real."""
    pl = proj.lines
    start, chain, local = proj.piece_arrays()
    a, b = proj.xy[start], proj.xy[start + 1]
    counts = np.diff(pl.offsets) - 1
    closed = pl.closed

    def neighbours(i, j):
        same = chain[i] == chain[j]
        d = np.abs(local[i] - local[j])
        wrap = closed[chain[i]] & (d == counts[chain[i]] - 1)
        adjacent = same & ((d == 1) | wrap | (d == 0))
        ri, rj = b[i] - a[i], b[j] - a[j]
        cross = ri[:, 0] * rj[:, 1] - ri[:, 1] * rj[:, 0]
        dot = (ri * rj).sum(axis=1)
        norm = np.hypot(ri[:, 0], ri[:, 1]) * np.hypot(rj[:, 0], rj[:, 1])
        folds = (np.abs(cross) <= 1e-9 * norm) & (dot < 0) & (d == 1)
        return adjacent & ~folds

    return neighbours


def split_points(proj: Projected, seg: Segments, tol: float, brute_force: bool = False,
                 crossings=None) -> Split:
    """Break points of every chain (see :class:`Split`). crossings: optional (piece, t) of
    exact events found in 3D (surface_crossings)."""
    pl = proj.lines
    start, chain, local = proj.piece_arrays()
    a, b = proj.xy[start], proj.xy[start + 1]
    counts = np.diff(pl.offsets) - 1
    closed = pl.closed

    neighbours = chain_neighbours(proj)
    ii, jj, ti, tj = find_intersections(a, b, tol, skip=neighbours, brute_force=brute_force)
    coincident = collinear_pairs(a, b, ii, jj, max(tol, COINCIDENT_PX))
    br_chain = [chain[ii], chain[jj]]
    br_u = [local[ii] + ti, local[jj] + tj]
    br_exact = [np.ones(len(ii), bool), np.ones(len(ii), bool)]
    if crossings is not None and len(crossings[0]):
        cp, ct = crossings
        br_chain.append(chain[cp])
        br_u.append(local[cp] + ct)
        br_exact.append(np.ones(len(cp), bool))
    # cusps: contour pieces whose carrying face flips between front- and back-facing. The
    # interpolated contour's true cusp lies near, not at, that vertex: split every vertex within
    # CUSP_RING pieces so each gets its own ray, and let refine_transitions find the exact point.
    front = seg.front[pl.piece_seg]
    is_contour = pl.kind[chain] == TYPE_CODE["contour"]
    flip = np.flatnonzero((local > 0) & is_contour & (front != np.roll(front, 1)))
    cand = flip[:, None] + np.arange(-CUSP_RING, CUSP_RING + 1)[None, :]
    valid = (cand >= 0) & (cand < len(chain))
    valid &= chain[np.clip(cand, 0, len(chain) - 1)] == chain[flip][:, None]
    near = cand[valid]
    br_chain.append(chain[near])
    br_u.append(local[near].astype(np.float64))
    br_exact.append(np.zeros(len(near), bool))
    # verification splits: no ray decides more than MAX_SPAN_PX of a curve, so an event no test
    # found (curves that only touch, non-generic views) is caught and bisected
    plen = np.hypot(*(b - a).T)
    extra = np.maximum(np.ceil(plen / MAX_SPAN_PX).astype(np.int64) - 1, 0)
    if extra.sum():
        piece = np.repeat(np.arange(len(plen)), extra)
        k = np.arange(int(extra.sum())) - np.repeat(np.cumsum(extra) - extra, extra) + 1
        br_chain.append(chain[piece])
        br_u.append(local[piece] + k / (extra[piece] + 1))
        br_exact.append(np.zeros(len(piece), bool))
    # chain ends (the start of a closed chain is no event: its QI change may be bisected away)
    n_chain = len(pl)
    br_chain += [np.arange(n_chain), np.arange(n_chain)]
    br_u += [np.zeros(n_chain), counts.astype(np.float64)]
    br_exact += [~closed, ~closed]
    return Split(np.concatenate(br_chain), np.concatenate(br_u), np.concatenate(br_exact), (ii, jj, ti, tj),
                 coincident)


def elementary_segments(proj: Projected, split: Split) -> Elementary:
    """Cut every chain at its break points into elementary segments. ``exact0`` marks segments
    whose start is an exact visibility event (an image intersection or a chain end)."""
    br_chain, br_u, br_exact = split.chain, split.u, split.exact
    if len(br_u) == 0:
        z = np.zeros(0)
        return Elementary(z.astype(np.int64), z, z, z.astype(np.int64), z, z.astype(bool))
    order = np.lexsort((br_u, br_chain))
    c, u, x = br_chain[order], br_u[order], br_exact[order]
    keep = np.concatenate([[True], (c[1:] != c[:-1]) | (u[1:] - u[:-1] > U_EPS)])
    group = np.cumsum(keep) - 1
    exact = np.zeros(int(keep.sum()), bool)
    np.logical_or.at(exact, group, x)
    c, u = c[keep], u[keep]
    same = c[1:] == c[:-1]
    chain, u0, u1 = c[:-1][same], u[:-1][same], u[1:][same]
    exact0 = exact[:-1][same]
    mid = 0.5 * (u0 + u1)
    counts = np.diff(proj.lines.offsets) - 1
    piece_local = np.minimum(np.floor(mid).astype(np.int64), counts[chain] - 1)
    mid_t = mid - piece_local
    mid_piece = proj.lines.piece_offsets()[chain] + piece_local
    return Elementary(chain, u0, u1, mid_piece, mid_t, exact0)


def point_on_piece(proj: Projected, piece: np.ndarray, t: np.ndarray, ortho: bool):
    """3D point, normal and depth at image fraction t along pieces (perspective-correct)."""
    start = piece_start_points(proj, piece)
    p0, p1 = proj.lines.points[start], proj.lines.points[start + 1]
    n0, n1 = proj.lines.normals[start], proj.lines.normals[start + 1]
    z0, z1 = proj.depth[start], proj.depth[start + 1]
    if ortho:
        t3 = t
    else:
        den = (1 - t) * z1 + t * z0
        t3 = np.where(den > 0, t * z0 / np.where(den > 0, den, 1), t)
    t3 = np.clip(t3, 0.0, 1.0)
    return (p0 + t3[:, None] * (p1 - p0), n0 + t3[:, None] * (n1 - n0),
            z0 + t3 * (z1 - z0))


def piece_start_points(proj: Projected, piece: np.ndarray) -> np.ndarray:
    po = proj.lines.piece_offsets()
    chain = np.searchsorted(po, piece, side="right") - 1
    return proj.lines.offsets[chain] + (piece - po[chain])


def qi_at(proj: Projected, seg: Segments, chain: np.ndarray, u: np.ndarray, caster, camera,
          cap: int | None = None) -> np.ndarray:
    """QI at chain parameters u (one ray each)."""
    counts = np.diff(proj.lines.offsets) - 1
    local = np.clip(np.floor(u).astype(np.int64), 0, counts[chain] - 1)
    piece = proj.lines.piece_offsets()[chain] + local
    return _qi_on_pieces(proj, seg, piece, u - local, caster, camera, cap)


def assign_qi(proj: Projected, seg: Segments, el: Elementary, caster, camera, cap: int | None = None) -> np.ndarray:
    """One ray per elementary segment; returns (E,) int32 QI, at most ``cap`` when given (a
    drawing without hidden lines only asks visible or not: a ray stops at the first occluder)."""
    return _qi_on_pieces(proj, seg, el.mid_piece, el.mid_t, caster, camera, cap)


def _qi_on_pieces(proj: Projected, seg: Segments, piece: np.ndarray, t: np.ndarray, caster, camera,
                  cap: int | None = None):
    pts, _, _ = point_on_piece(proj, piece, t, camera.ortho)
    rows = proj.lines.piece_seg[piece]
    own = seg.verts[rows]
    sheet = sheet_faces(caster.mesh, seg, rows, pts, camera)
    radius = np.where(sheet >= 0, self_radius(caster.mesh, own), 0.0)
    max_turn = np.where(seg.kind[rows] == TYPE_CODE["contour"], np.pi / 2, EDGE_SHEET_MAX_TURN)
    return caster.count_occluders(pts, own, camera, sheet_radius=radius, sheet_face=np.maximum(sheet, 0),
                                  sheet_max_turn=max_turn, cap=cap)


SHEET_TYPES = tuple(TYPE_CODE[k] for k in ("contour", "silhouette", "boundary", "crease", "section"))
EDGE_SHEET_MAX_TURN = np.radians(30.0)  # a mesh edge's grazing sheet bends at most this much


def sheet_faces(mesh, seg: Segments, rows: np.ndarray, pts: np.ndarray, camera) -> np.ndarray:
    """(N,) the face whose smooth sheet a line point's ray may graze (see
    RayCaster.count_occluders), -1 for none. An interpolated contour grazes its carrying face's
    sheet. A mesh edge lies on its faces exactly, but the faces on its more grazing side may
    stand for a curved sheet (a crease beside a contour, where refinement bulged them by a
    fraction of a pixel): that side's sheet. On flat faces the rule skips nothing, so a
    faceted solid keeps exact visibility. Intersections and other lines: none."""
    kind = seg.kind[rows]
    face, other = seg.face[rows], seg.face2[rows]
    out = np.where(np.isin(kind, SHEET_TYPES), face, -1)
    two = (kind != TYPE_CODE["contour"]) & (out >= 0) & (other >= 0)
    if two.any():
        k = np.flatnonzero(two)
        view = camera.view_vectors(pts[k])
        g0 = np.abs(np.einsum("ij,ij->i", mesh.normals_of(face[k]), view))
        g1 = np.abs(np.einsum("ij,ij->i", mesh.normals_of(other[k]), view))
        out[k] = np.where(g1 < g0, other[k], face[k])
    return out


def hide_coincident(proj: Projected, el: Elementary, qi: np.ndarray, ortho: bool, coincident: tuple) -> np.ndarray:
    """Where two pieces lie on one image line, the farther one is behind the nearer (a ray
    grazing exactly along the nearer line may miss it): its QI is at least one. Equal depth (the same
    3D line twice): the later chain gives way, so the line is drawn once."""
    """``coincident``: (i, j) piece pairs on one image line (:attr:`Split.coincident`)."""
    if len(coincident[0]) == 0 or len(el.chain) == 0:
        return qi
    ci, cj = coincident
    partners = np.concatenate([np.stack([ci, cj], 1), np.stack([cj, ci], 1)])
    partners = partners[np.lexsort((partners[:, 1], partners[:, 0]))]
    lo = np.searchsorted(partners[:, 0], el.mid_piece, side="left")
    hi = np.searchsorted(partners[:, 0], el.mid_piece, side="right")
    n = hi - lo
    if n.sum() == 0:
        return qi
    e = np.repeat(np.arange(len(el.chain)), n)
    q = partners[np.repeat(lo, n) + (np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)), 1]
    p = el.mid_piece[e]
    start = piece_start_points(proj, p)
    m = proj.xy[start] + el.mid_t[e][:, None] * (proj.xy[start + 1] - proj.xy[start])
    _, _, depth_p = point_on_piece(proj, p, el.mid_t[e], ortho)
    qs = piece_start_points(proj, q)
    qa, qb = proj.xy[qs], proj.xy[qs + 1]
    d = qb - qa
    s = np.einsum("ij,ij->i", m - qa, d) / np.maximum(np.einsum("ij,ij->i", d, d), 1e-300)
    inside = (s > 1e-9) & (s < 1 - 1e-9)
    _, _, depth_q = point_on_piece(proj, q, np.clip(s, 0, 1), ortho)
    scale = 1e-9 * np.maximum(np.abs(depth_p), np.abs(depth_q))   # relative: models of any size
    behind = (depth_q < depth_p - scale) | ((np.abs(depth_q - depth_p) <= scale) & (q < p))
    hidden = np.zeros(len(el.chain), bool)
    hidden[e[inside & behind]] = True
    # at least one surface in front; the ray may already have counted it (a crease on the line)
    return np.where(hidden, np.maximum(qi, 1), qi).astype(qi.dtype)


def refine_transitions(proj: Projected, seg: Segments, el: Elementary, qi: np.ndarray, caster,
                       camera, cap: int | None = None) -> tuple[Elementary, int, np.ndarray]:
    """Move every QI change that is not at an exact event (near a cusp, at a verification
    split, across a closed chain's start) to where the rays say it is, by bisection between
    the two segments' ray points. Returns the updated segments, the rays cast, and their QI."""
    n = len(el.chain)
    if n < 2:
        return el, 0, qi
    mid = 0.5 * (el.u0 + el.u1)
    k = np.flatnonzero((el.chain[1:] == el.chain[:-1]) & (qi[1:] != qi[:-1]) & ~el.exact0[1:])
    nxt = k + 1
    # closed chains: the last segment runs on into the first
    counts = np.diff(proj.lines.offsets) - 1
    first = np.flatnonzero(np.concatenate([[True], el.chain[1:] != el.chain[:-1]]))
    last = np.concatenate([first[1:], [n]]) - 1
    ring = proj.lines.closed[el.chain[first]] & (qi[first] != qi[last]) & ~el.exact0[first] & (first != last)
    k = np.concatenate([k, last[ring]])
    nxt = np.concatenate([nxt, first[ring]])
    if len(k) == 0:
        return el, 0, qi
    ch = el.chain[k]
    period = counts[ch].astype(np.float64)
    lo = mid[k].copy()
    hi = np.where(nxt < k, mid[nxt] + period, mid[nxt])   # unwrap across the chain's start
    # the side of a point is whether its QI reaches the lower QI + 1: the same test whichever
    # way the chain runs, so a span holding more than one change gives the same cut either way
    # (testing "QI equal to the start's" would not, and vertex order would move lines)
    thr = np.minimum(qi[k], qi[nxt]) + 1
    lo_side = qi[k] >= thr
    for _ in range(BISECT_STEPS):
        m = 0.5 * (lo + hi)
        q = qi_at(proj, seg, ch, np.mod(m, period), caster, camera, cap)
        left = (q >= thr) == lo_side
        lo = np.where(left, m, lo)
        hi = np.where(left, hi, m)
    cut = 0.5 * (lo + hi)
    u0, u1 = el.u0.copy(), el.u1.copy()
    plain = nxt > k
    u1[k[plain]] = cut[plain]
    u0[nxt[plain]] = cut[plain]
    out = Elementary(el.chain, u0, u1, el.mid_piece, el.mid_t, el.exact0)
    wraps = ~plain
    if not wraps.any():
        return out, len(k) * BISECT_STEPS, qi
    # across a closed chain's start: split the last segment (cut before the chain's end) or the
    # first one (cut after it); the piece beyond the cut becomes a segment of its own
    kw, nw, cw, pw = k[wraps], nxt[wraps], cut[wraps], period[wraps]
    in_last = cw <= pw
    new_u0 = np.where(in_last, cw, 0.0)
    new_u1 = np.where(in_last, pw, cw - pw)
    new_qi = np.where(in_last, qi[nw], qi[kw])
    src = np.where(in_last, kw, nw)
    u1[kw[in_last]] = cw[in_last]
    u0[nw[~in_last]] = cw[~in_last] - pw[~in_last]
    add = Elementary(el.chain[src], new_u0, new_u1, el.mid_piece[src], el.mid_t[src], np.zeros(len(src), bool))
    merged = _append(Elementary(el.chain, u0, u1, el.mid_piece, el.mid_t, el.exact0), add)
    qi_all = np.concatenate([qi, new_qi]).astype(qi.dtype)
    keep = merged.u1 - merged.u0 > U_EPS
    order = np.flatnonzero(keep)[np.lexsort((merged.u0[keep], merged.chain[keep]))]
    return merged.take(order), len(k) * BISECT_STEPS, qi_all[order]


def _append(a: Elementary, b: Elementary) -> Elementary:
    return Elementary(*(np.concatenate([getattr(a, f), getattr(b, f)])
                        for f in ("chain", "u0", "u1", "mid_piece", "mid_t", "exact0")))


SELF_RADIUS_EDGES = 2.0  # hits nearer than this many local edge lengths count as the point's own sheet


def self_radius(mesh, verts: np.ndarray) -> np.ndarray:
    """(N,) world radius of a point's own neighbourhood: a multiple of the longest edge among
    the vertices it lies on (its face, or its mesh edge)."""
    v = np.where(verts[..., None] >= 0, mesh.vertices[np.maximum(verts, 0)], np.nan)
    size = np.zeros(len(verts))
    for a, b in ((0, 1), (1, 2), (0, 2)):
        d = np.linalg.norm(v[:, a] - v[:, b], axis=1)
        size = np.fmax(size, np.nan_to_num(d, nan=0.0))
    return SELF_RADIUS_EDGES * size
