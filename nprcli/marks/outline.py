"""Filled geometry of variable-width strokes.

A stroke is a polyline with per-vertex full widths.  Its ink is the union of
the disks of radius ``width/2`` swept along the polyline (round joins; round,
butt or square caps at the two ends of an open stroke).

:func:`stroke_polygons` returns that region as a list of *simple* polygons
whose union is the stroke; :func:`stroke_outlines` builds them for many
strokes in one pass (stroke_polygons is it on a single stroke).  Overlap
between polygons is intentional and harmless: SVG draws them as one
``<path fill-rule="nonzero">`` (all polygons have the same orientation, so
overlaps add up instead of cancelling) and the PNG rasterizer fills every
polygon separately into the same mask.

Construction
------------
The stroke is cut into *runs*.  A run is a maximal sequence of segments whose
interior joints turn by less than 45 degrees, whose total turning stays below
90 degrees, whose width changes slowly, and whose segments are long enough for
the inner-side offset lines to meet inside both segments.  A run becomes one
polygon: left offset forward (arcs on the outer side of joints, offset-line
intersections on the inner side), end cap, right offset backward, start cap.
Everything else (sharp joints, 180-degree turn-backs, thick lines on short
segments, fast width changes) falls back to single-segment runs, i.e. tapered
capsules: the convex hull of the two end disks, or just the larger disk if
one contains the other.  Runs meet at a vertex with round caps of the same
radius, which is exactly a round join of the union.

Orientation: every polygon has a negative shoelace area
``sum(x_i*y_{i+1} - x_{i+1}*y_i)/2`` in the raw coordinates, i.e. it runs
counter-clockwise as seen on screen in a y-down image frame.
"""

from __future__ import annotations

import math
from typing import Callable, Iterable

import numpy as np

__all__ = ["stroke_polygons", "stroke_outlines", "polygons_to_svg_path", "fmt_num", "CAPS"]

CAPS = ("round", "butt", "square")

_EPS = 1e-9  # px; points closer than this are duplicates
_MAX_JOINT_TURN = math.radians(45.0)
_RUN_TURN_BUDGET = math.radians(90.0)
_MAX_TAPER = 0.3  # max |dr/ds| of a segment inside a multi-segment run
_TINY_ANGLE = 1e-7
_MAX_ARC_STEP = math.pi / 2  # a semicircle always gets >= 2 chords


def _wrap(a: np.ndarray) -> np.ndarray:
    """Wrap angles into (-pi, pi]."""
    return np.pi - np.mod(np.pi - a, 2.0 * np.pi)


def _arc_npts(radius: np.ndarray, sweep: np.ndarray, tol: float) -> np.ndarray:
    """Points (including both ends) of an arc with chord error <= tol."""
    radius = np.asarray(radius, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        c = 1.0 - tol / radius
    step = 2.0 * np.arccos(np.clip(np.nan_to_num(c, nan=-1.0, neginf=-1.0), -1.0, 1.0))
    step = np.minimum(step, _MAX_ARC_STEP)
    n = np.ceil(np.abs(sweep) / step)
    n = np.maximum(n, 1).astype(np.int64) + 1
    return np.where((radius > 0) & (np.abs(sweep) > _TINY_ANGLE), n, 1)


def _single_disk(center, r, cap, tol):
    if r <= 0 or cap == "butt":
        return []
    cx, cy = center
    if cap == "square":
        ang = math.pi / 4 - np.arange(4) * (math.pi / 2)
        rr = r * math.sqrt(2.0)
    else:
        n = int(_arc_npts(np.array([r]), np.array([2 * np.pi]), tol)[0]) - 1
        n = max(n, 8)
        ang = -np.arange(n) * (2 * np.pi / n)
        rr = r
    return [np.column_stack([cx + rr * np.cos(ang), cy + rr * np.sin(ang)])]


def stroke_polygons(
    points,
    widths,
    closed: bool = False,
    cap: str = "round",
    tolerance: float = 0.1,
) -> list[np.ndarray]:
    """Return simple polygons whose union is the stroke.

    ``points`` (N,2) px, ``widths`` (N,) full widths in px (a scalar is
    broadcast), ``closed`` joins the last point to the first (no caps).
    ``cap`` is 'round', 'butt' or 'square' (open strokes only).
    ``tolerance`` is the maximum chord error of the arc approximation in px.

    Each polygon is an (M,2) float64 array without repeated closing point,
    simple, and has negative shoelace area (counter-clockwise on screen in a
    y-down frame).  Zero-width strokes give an empty list.
    """
    xy, starts, counts, _ = stroke_outlines([(points, widths, closed, cap)], tolerance)
    return [xy[i:i + n] for i, n in zip(starts.tolist(), counts.tolist())]


def stroke_outlines(strokes, tolerance: float = 0.1):
    """:func:`stroke_polygons` of many strokes at once, packed.

    ``strokes``: a sequence of (points, widths, closed, cap). Returns (xy (M, 2), starts (K,),
    counts (K,), owner (K,)): polygon k is ``xy[starts[k]:starts[k] + counts[k]]`` and belongs
    to stroke ``owner[k]``, strokes in turn, each stroke's in the order stroke_polygons (this
    function on that stroke alone) gives them; equal to those up to rounding, as the runs'
    turning budget is summed over the whole batch. One pass of numpy over all strokes: for
    many short strokes (hatching, pencil strokes) it costs a fraction of one call per stroke.
    """
    tol = float(tolerance)
    if not (tol > 0 and math.isfinite(tol)):
        raise ValueError("tolerance must be a positive finite number")
    cmap = {"round": 0, "butt": 1, "square": 2}
    n_in = len(strokes)
    empty = (np.zeros((0, 2)), np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0, np.int64))
    if n_in == 0:
        return empty
    pts, wds, lens = [], [], []
    closed_in = np.zeros(n_in, bool)
    cap_in = np.zeros(n_in, np.int64)
    for i, (p, w, c, cap) in enumerate(strokes):
        if cap not in CAPS:
            raise ValueError(f"cap must be one of {CAPS}, got {cap!r}")
        p = np.asarray(p, dtype=np.float64).reshape(-1, 2)
        w = np.asarray(w, dtype=np.float64)
        pts.append(p)
        wds.append(np.broadcast_to(w.reshape(-1) if w.ndim else w, (len(p),)))
        lens.append(len(p))
        closed_in[i] = bool(c)
        cap_in[i] = cmap[cap]
    P = np.concatenate(pts)
    W = np.concatenate(wds).astype(np.float64)
    sid = np.repeat(np.arange(n_in), lens)
    # ---- clean up: drop non-finite points, merge repeated ones (widest disk kept) ----
    W = np.where(np.isfinite(W), np.maximum(W, 0.0), 0.0)
    ok = np.isfinite(P).all(axis=1)
    if not ok.all():
        P, W, sid = P[ok], W[ok], sid[ok]
    if len(P) == 0:
        return empty
    step = np.hypot(*np.diff(P, axis=0).T)
    starts = np.flatnonzero(np.r_[True, (step > _EPS) | (sid[1:] != sid[:-1])])
    W = np.maximum.reduceat(W, starts)
    P, sid = P[starts], sid[starts]
    first = np.flatnonzero(np.r_[True, sid[1:] != sid[:-1]])
    last = np.r_[first[1:], len(P)] - 1
    s_of = sid[first]
    dup = closed_in[s_of] & (last > first) & (np.hypot(*(P[last] - P[first]).T) <= _EPS)
    if dup.any():
        W[first[dup]] = np.maximum(W[first[dup]], W[last[dup]])
        keep = np.ones(len(P), bool)
        keep[last[dup]] = False
        P, W, sid = P[keep], W[keep], sid[keep]
        first = np.flatnonzero(np.r_[True, sid[1:] != sid[:-1]])
        last = np.r_[first[1:], len(P)] - 1
    n = last - first + 1
    s_of = sid[first]
    wmax = np.maximum.reduceat(W, first)
    has_ink = wmax > 0
    singles = [(int(s_of[i]), _single_disk(P[first[i]], 0.5 * float(W[first[i]]),
                                           CAPS[cap_in[s_of[i]]], tol))
               for i in np.flatnonzero(has_ink & (n == 1))]
    main = np.flatnonzero(has_ink & (n > 1))
    polys_xy, polys_owner, polys_count = [], [], []
    if len(main):
        xy, cnt, own = _outlines_main(P, 0.5 * W, first[main], n[main], s_of[main],
                                      closed_in[s_of[main]], cap_in[s_of[main]], tol)
        polys_xy.append(xy)
        polys_count.append(cnt)
        polys_owner.append(own)
    for s, polys in singles:
        for q in polys:
            polys_xy.append(q)
            polys_count.append(np.array([len(q)]))
            polys_owner.append(np.array([s]))
    if not polys_xy:
        return empty
    counts = np.concatenate(polys_count).astype(np.int64)
    owner = np.concatenate(polys_owner).astype(np.int64)
    xy = np.concatenate(polys_xy)
    starts = np.cumsum(counts) - counts
    if singles:  # stroke order
        o = np.argsort(owner, kind="stable")
        parts = [xy[starts[k]:starts[k] + counts[k]] for k in o.tolist()]
        xy, counts, owner = np.concatenate(parts), counts[o], owner[o]
        starts = np.cumsum(counts) - counts
    return xy, starts, counts, owner


def _outlines_main(P0, R0, first, n, owner, closed, capc, tol):
    """The construction (module docstring) for strokes of >= 2 points, in one pass: stroke i is
    P0[first[i]:first[i] + n[i]] (radii R0), its vertex arrays packed one stroke after the
    other with the first point repeated at the end of a closed stroke."""
    nv_k = n + closed.astype(np.int64)
    NV = int(nv_k.sum())
    kv = np.repeat(np.arange(len(n)), nv_k)  # stroke (ordinal) of every vertex
    vstart = np.cumsum(nv_k) - nv_k
    local = np.arange(NV) - vstart[kv]
    src = first[kv] + local % n[kv]
    P = P0[src]
    R = R0[src]
    vfirst, vlast = vstart, vstart + nv_k - 1
    is_last = np.zeros(NV, bool)
    is_last[vlast] = True
    segv = np.flatnonzero(~is_last)  # segment s runs from vertex segv[s] to segv[s] + 1

    def sidx(v):  # the segment leaving vertex v
        return v - kv[v]

    D = P[segv + 1] - P[segv]
    d = np.hypot(D[:, 0], D[:, 1])
    U = D / d[:, None]
    Nn = np.column_stack([-U[:, 1], U[:, 0]])
    r0, r1 = R[segv], R[segv + 1]
    a = (r0 - r1) / d
    contained = np.abs(a) >= 1.0 - 1e-12
    ac = np.clip(a, -1.0 + 1e-12, 1.0 - 1e-12)
    b = np.sqrt(1.0 - ac * ac)
    mL = ac[:, None] * U + b[:, None] * Nn
    mR = ac[:, None] * U - b[:, None] * Nn
    angL = np.arctan2(mL[:, 1], mL[:, 0])
    angR = np.arctan2(mR[:, 1], mR[:, 0])
    ink = np.maximum(r0, r1) > 0
    bad = contained | (np.abs(a) > _MAX_TAPER) | ~ink

    # ---- joints ----
    brk = np.ones(NV, dtype=bool)
    dL = np.zeros(NV)
    dR = np.zeros(NV)
    XL = np.zeros((NV, 2))
    XR = np.zeros((NV, 2))
    t1L = np.zeros(NV)
    t2L = np.zeros(NV)
    t1R = np.zeros(NV)
    t2R = np.zeros(NV)
    is_first = np.zeros(NV, bool)
    is_first[vfirst] = True
    j = np.flatnonzero(~is_first & ~is_last)
    if len(j):
        sa = sidx(j)
        sb = sa - 1
        u0, u1 = U[sb], U[sa]
        theta = np.arctan2(u0[:, 0] * u1[:, 1] - u0[:, 1] * u1[:, 0], (u0 * u1).sum(axis=1))
        jb = (np.abs(theta) > _MAX_JOINT_TURN) | (R[j] <= _EPS) | bad[sb] | bad[sa]
        dL[j] = _wrap(angL[sa] - angL[sb])
        dR[j] = _wrap(angR[sb] - angR[sa])
        Pj = P[j]
        Rj = R[j][:, None]
        for m, dd, X, t1, t2 in ((mL, dL, XL, t1L, t2L), (mR, dR, XR, t1R, t2R)):
            A = P[segv] + r0[:, None] * m  # offset segment starts
            B = P[segv + 1] + r1[:, None] * m  # offset segment ends
            e1 = A[sb] - B[sb]
            e2 = B[sa] - A[sa]
            w = A[sa] - B[sb]
            den = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
            with np.errstate(divide="ignore", invalid="ignore"):
                tt1 = (w[:, 0] * e2[:, 1] - w[:, 1] * e2[:, 0]) / den
                tt2 = (w[:, 0] * e1[:, 1] - w[:, 1] * e1[:, 0]) / den
            concave = dd[j] > _TINY_ANGLE
            okx = np.isfinite(tt1) & np.isfinite(tt2) & (tt1 >= 0) & (tt1 <= 1) & (tt2 >= 0) & (tt2 <= 1)
            jb |= concave & ~okx
            use = concave & okx & ~jb
            tt1 = np.where(use, tt1, 0.0)
            X[j] = np.where(use[:, None], B[sb] + tt1[:, None] * e1, Pj + Rj * m[sb])
            t1[j] = tt1
            t2[j] = np.where(use, tt2, 0.0)
        brk[j] = jb
        for t1, t2 in ((t1L, t2L), (t1R, t2R)):
            t1[brk] = 0.0
            t2[brk] = 0.0
        # inner retractions from both ends of a segment must not overlap
        viol = (t2L[segv] + t1L[segv + 1] > 1.0) | (t2R[segv] + t1R[segv + 1] > 1.0)
        brk[segv[viol]] = True
        brk[segv[viol] + 1] = True
        # total turning budget per run
        turn = np.where(brk, 0.0, np.maximum(np.abs(dL), np.abs(dR)))
        cum = np.cumsum(turn)
        rs = np.maximum.accumulate(np.where(brk, np.arange(NV), 0))
        bucket = np.floor((cum - cum[rs]) / _RUN_TURN_BUDGET)
        brk[1:] |= bucket[1:] != bucket[:-1]
        brk[vfirst] = True
        brk[vlast] = True

    # ---- runs: between consecutive breaks of one stroke ----
    bv = np.flatnonzero(brk)
    s_k, e_k = bv[:-1], bv[1:]
    same = kv[s_k] == kv[e_k]
    s_k, e_k = s_k[same], e_k[same]
    keep = ink[sidx(s_k)]  # runs of >1 segment always have ink; drop empty segments
    s_k, e_k = s_k[keep], e_k[keep]
    K = len(s_k)
    if K == 0:
        return np.zeros((0, 2)), np.zeros(0, np.int64), np.zeros(0, np.int64)
    m_k = e_k - s_k
    single_contained = (m_k == 1) & contained[sidx(s_k)]

    def caps(vert, seg, is_end, ctype):
        cx = np.zeros((K, 3))
        cy = np.zeros((K, 3))
        rad = np.zeros((K, 3))
        a0 = np.zeros((K, 3))
        sw = np.zeros((K, 3))
        npts = np.zeros((K, 3), dtype=np.int64)
        pc = P[vert]
        rv = R[vert]
        cx[:] = pc[:, :1]
        cy[:] = pc[:, 1:]
        aseg = ac[seg]
        sgn = 1.0 if is_end else -1.0
        rnd = ctype == 0
        rad[rnd, 0] = rv[rnd]
        a0[rnd, 0] = (angL if is_end else angR)[seg][rnd]
        sw[rnd, 0] = -2.0 * np.arccos(sgn * aseg[rnd])
        npts[rnd, 0] = -1
        flat = ~rnd
        if flat.any():
            rf = rv[flat][:, None]
            ml = (mL if is_end else mR)[seg][flat]
            mr = (mR if is_end else mL)[seg][flat]
            cx[flat, 0] += rf[:, 0] * ml[:, 0]
            cy[flat, 0] += rf[:, 0] * ml[:, 1]
            cx[flat, 2] += rf[:, 0] * mr[:, 0]
            cy[flat, 2] += rf[:, 0] * mr[:, 1]
            npts[flat, 0] = 1
            npts[flat, 2] = 1
            sq = ctype == 2
            if sq.any():
                uu = sgn * U[seg][sq]
                rq = rv[sq]
                bq = b[seg][sq]
                cx[sq, 1] += rq * aseg[sq] * U[seg][sq, 0]
                cy[sq, 1] += rq * aseg[sq] * U[seg][sq, 1]
                rad[sq, 1] = rq * np.sqrt(1.0 + bq * bq)
                half = np.arctan2(bq, 1.0)
                a0[sq, 1] = np.arctan2(uu[:, 1], uu[:, 0]) + half
                sw[sq, 1] = -2.0 * half
                npts[sq, 1] = 2
        return cx, cy, rad, a0, sw, npts

    open_k = ~closed[kv[s_k]]
    end_t = np.where((e_k == vlast[kv[e_k]]) & open_k, capc[kv[e_k]], 0)
    start_t = np.where((s_k == vfirst[kv[s_k]]) & open_k, capc[kv[s_k]], 0)
    E = caps(e_k, sidx(e_k) - 1, True, end_t)
    S = caps(s_k, sidx(s_k), False, start_t)
    if single_contained.any():
        sc = single_contained
        big = np.where(R[s_k] >= R[e_k], s_k, e_k)[sc]
        for arr in E + S:
            arr[sc] = 0
        E[0][sc, 0] = P[big, 0]
        E[1][sc, 0] = P[big, 1]
        E[2][sc, 0] = R[big]
        E[4][sc, 0] = -2.0 * np.pi
        E[5][sc, 0] = -1

    # ---- assemble items in polygon order ----
    cnt = 2 * m_k + 4
    T = int(cnt.sum())
    rid = np.repeat(np.arange(K), cnt)
    item_off = np.cumsum(cnt) - cnt
    p = np.arange(T) - item_off[rid]
    m = m_k[rid]
    s = s_k[rid]
    e = e_k[rid]
    cx = np.empty(T)
    cy = np.empty(T)
    rad = np.zeros(T)
    a0 = np.zeros(T)
    sw = np.zeros(T)
    npts = np.full(T, -1, dtype=np.int64)
    isL = p < m - 1
    if isL.any():
        v = (s + 1 + p)[isL]
        cvx = dL[v] <= _TINY_ANGLE
        cx[isL] = np.where(cvx, P[v, 0], XL[v, 0])
        cy[isL] = np.where(cvx, P[v, 1], XL[v, 1])
        rad[isL] = np.where(cvx, R[v], 0.0)
        a0[isL] = angL[sidx(v) - 1]
        sw[isL] = np.where(cvx, dL[v], 0.0)
    isR = (p >= m + 2) & (p <= 2 * m)
    if isR.any():
        v = (e - 1 - (p - m - 2))[isR]
        cvx = dR[v] <= _TINY_ANGLE
        cx[isR] = np.where(cvx, P[v, 0], XR[v, 0])
        cy[isR] = np.where(cvx, P[v, 1], XR[v, 1])
        rad[isR] = np.where(cvx, R[v], 0.0)
        a0[isR] = angR[sidx(v)]
        sw[isR] = np.where(cvx, dR[v], 0.0)
    for mask, kk, CC in (((p >= m - 1) & (p <= m + 1), p - (m - 1), E),
                         (p >= 2 * m + 1, p - (2 * m + 1), S)):
        r_ = rid[mask]
        k_ = kk[mask]
        cx[mask] = CC[0][r_, k_]
        cy[mask] = CC[1][r_, k_]
        rad[mask] = CC[2][r_, k_]
        a0[mask] = CC[3][r_, k_]
        sw[mask] = CC[4][r_, k_]
        npts[mask] = CC[5][r_, k_]
    auto = npts < 0
    npts[auto] = _arc_npts(rad[auto], sw[auto], tol)

    # ---- points ----
    total = int(npts.sum())
    it = np.repeat(np.arange(T), npts)
    pt_off = np.cumsum(npts) - npts
    local = np.arange(total) - pt_off[it]
    frac = local / np.maximum(npts[it] - 1, 1)
    ang = a0[it] + sw[it] * frac
    rr = rad[it]
    xy = np.column_stack([cx[it] + rr * np.cos(ang), cy[it] + rr * np.sin(ang)])

    # ---- split into polygons, removing (cyclically) repeated points ----
    per_run = np.add.reduceat(npts, item_off)
    poly = np.repeat(np.arange(K), per_run)
    pfirst = np.cumsum(per_run) - per_run
    plast = pfirst + per_run - 1
    dup = np.zeros(total, dtype=bool)
    step = np.hypot(*np.diff(xy, axis=0).T) <= _EPS
    dup[1:] = step & (poly[1:] == poly[:-1])
    wrap_dup = np.hypot(*(xy[plast] - xy[pfirst]).T) <= _EPS
    dup[plast[wrap_dup & (per_run > 1)]] = True
    xy = xy[~dup]
    counts = np.bincount(poly[~dup], minlength=K)
    good = counts >= 3
    keep_pts = np.repeat(good, counts)
    return xy[keep_pts], counts[good], owner[kv[s_k]][good]


def fmt_num(x: float, decimals: int = 2) -> str:
    """Format a number with at most ``decimals`` decimals, no trailing zeros,
    never '-0'."""
    x = float(x)
    if not math.isfinite(x):
        raise ValueError(f"cannot format non-finite number {x!r}")
    s = f"{x:.{int(decimals)}f}"
    if "." in s:
        s = s.rstrip("0").rstrip(".")
    if s in ("-0", "", "-"):
        s = "0"
    return s


def polygons_to_svg_path(
    polygons: Iterable[np.ndarray],
    fmt: Callable[[float], str] | None = None,
) -> str:
    """'M x,y L x,y ... Z M ...' path data for a list of polygons.

    ``fmt`` formats one coordinate (default :func:`fmt_num`, 2 decimals).
    Polygons with fewer than 3 points are skipped.
    """
    if fmt is None or fmt is fmt_num:
        return _svg_path_default(polygons)
    f = fmt
    out: list[str] = []
    for poly in polygons:
        q = np.asarray(poly, dtype=np.float64).reshape(-1, 2)
        if len(q) < 3:
            continue
        pts = [f"{f(x)},{f(y)}" for x, y in q.tolist()]
        out.append("M " + pts[0] + " L " + " L ".join(pts[1:]) + " Z")
    return " ".join(out)


def _svg_path_default(polygons: Iterable[np.ndarray]) -> str:
    """Fast path equal to formatting every coordinate with :func:`fmt_num`.

    Coordinates are rounded to 2 decimals first; ``repr`` of such a double is
    its shortest round-trip string (at most 2 decimals), so only a trailing
    '.0' has to go.  Adding 0.0 turns -0.0 into 0.0.
    """
    qs = [np.asarray(p, dtype=np.float64).reshape(-1, 2) for p in polygons]
    qs = [q for q in qs if len(q) >= 3]
    if not qs:
        return ""
    allq = np.vstack(qs)
    if not np.isfinite(allq).all():
        raise ValueError("cannot format non-finite coordinates")
    allq_src = allq
    scaled = allq * 100.0
    near_tie = np.abs(np.abs(scaled - np.trunc(scaled)) - 0.5) < 1e-6
    allq = np.round(allq, 2)
    if near_tie.any():  # let Python's exact decimal rounding decide ties
        allq[near_tie] = [float(f"{v:.2f}") for v in allq_src[near_tie].tolist()]
    allq = allq + 0.0
    if np.abs(allq).max() >= 1e15:  # repr would switch to exponent notation
        return polygons_to_svg_path(qs, lambda v: fmt_num(v))
    tok = [f"{x!r},{y!r}" for x, y in allq.tolist()]
    out: list[str] = []
    k = 0
    for q in qs:
        n = len(q)
        out.append("M " + " L ".join(tok[k:k + n]) + " Z")
        k += n
    return " ".join(out).replace(".0,", ",").replace(".0 ", " ")
