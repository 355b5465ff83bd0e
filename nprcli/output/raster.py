"""Exact-coverage scanline rasterization of polygons, sparse and in bands (numpy only).

The anti-aliasing of the PNG output: every pixel a polygon touches gets the exact area of the
polygon inside it, as AGG, font-rs and Skia's analytic AA compute it. Each polygon edge is cut
at the pixel grid into pieces that lie inside one pixel cell; a piece going down by ``dy``
(signed) whose mean x sits at ``f`` across its cell adds ``dy * (1 - f)`` to its cell (the
trapezoid between the piece and the cell's right side) and ``dy`` to every cell right of it in
the row. Sorting a polygon's cells along each row and summing gives the covered area of every
cell its outline passes through; between two such cells the running sum is the share of the
row inside the polygon, so runs of interior pixels come out as spans without visiting any
pixel outside the ink. Cost and memory grow with the length of the outlines and the area of
ink, not with the image.

The polygons of one group (the outline pieces of one stroke, which overlap where its runs
meet) are united by the nonzero rule, as one SVG path is filled: a pixel one of them covers
fully is covered; a pixel that only one touches has that polygon's exact coverage; where
several share a pixel none covers, their union is measured on UNION_ROWS sub-rows of the
pixel, exactly along each sub-row (the only place the result is sampled, at joints of runs).

:func:`coverage` yields, band of rows by band, the (pixel, group, coverage) triples; the PNG
writer (nprcli.output.png) composites them.
"""

from __future__ import annotations

import math

import numpy as np

BAND_ROWS = 256  # rows per band: bounds the interior-span expansion on inky drawings


def _edges(xy: np.ndarray, starts: np.ndarray, counts: np.ndarray):
    """Edges (x0, y0, x1, y1, polygon) of closed polygons packed in ``xy``: polygon i is
    xy[starts[i]:starts[i] + counts[i]], its last vertex joined to its first."""
    n = len(xy)
    pid = np.repeat(np.arange(len(starts)), counts)
    nxt = np.arange(1, n + 1)
    ends = starts + counts - 1
    nxt[ends] = starts
    return xy[:, 0], xy[:, 1], xy[nxt, 0], xy[nxt, 1], pid


def _clip(x0, y0, x1, y1, pid, width: int, height: int):
    """Edges restricted to 0 <= y <= height, cut at x = 0 and x = width and clamped into
    0 <= x <= width: what is left of the image is equivalent to a vertical edge on x = 0 for
    the pixels in it; what is right of it is dropped (it covers no pixel of the image)."""
    dy = y1 - y0
    keep = dy != 0  # horizontal edges add nothing
    x0, y0, x1, y1, pid, dy = x0[keep], y0[keep], x1[keep], y1[keep], pid[keep], dy[keep]
    inside = (np.minimum(y0, y1) >= 0) & (np.maximum(y0, y1) <= height) & \
        (np.minimum(x0, x1) >= 0) & (np.maximum(x0, x1) <= width)
    if inside.all():
        return x0, y0, x1, y1, pid
    a, b = np.flatnonzero(inside), np.flatnonzero(~inside)
    X0, Y0, X1, Y1, P = x0[b], y0[b], x1[b], y1[b], pid[b]
    DX, DY = X1 - X0, Y1 - Y0
    ta, tb = (0.0 - Y0) / DY, (height - Y0) / DY
    lo, hi = np.maximum(np.minimum(ta, tb), 0.0), np.minimum(np.maximum(ta, tb), 1.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        tx = np.column_stack([(0.0 - X0) / DX, (width - X0) / DX])
    tx = np.where(np.isfinite(tx) & (tx > lo[:, None]) & (tx < hi[:, None]), tx, hi[:, None])
    t = np.sort(np.column_stack([lo, tx, hi]), axis=1)  # (m, 4) cuts: three sub-edges each
    ta, tb = t[:, :-1].ravel(), t[:, 1:].ravel()
    k = np.repeat(np.arange(len(b)), 3)
    ok = tb > ta
    ta, tb, k = ta[ok], tb[ok], k[ok]
    sx0, sy0 = X0[k] + ta * DX[k], Y0[k] + ta * DY[k]
    sx1, sy1 = X0[k] + tb * DX[k], Y0[k] + tb * DY[k]
    right = 0.5 * (sx0 + sx1) >= width
    sx0, sx1 = np.clip(sx0, 0.0, width), np.clip(sx1, 0.0, width)
    sy0, sy1 = np.clip(sy0, 0.0, height), np.clip(sy1, 0.0, height)
    ok = ~right & (sy1 != sy0)
    return (np.concatenate([x0[a], sx0[ok]]), np.concatenate([y0[a], sy0[ok]]),
            np.concatenate([x1[a], sx1[ok]]), np.concatenate([y1[a], sy1[ok]]),
            np.concatenate([pid[a], P[k[ok]]]))


def _crossings(lo, hi):
    """(first integer strictly above lo, how many integers lie strictly between lo and hi)."""
    first = np.floor(lo) + 1.0
    last = np.ceil(hi) - 1.0
    return first, np.maximum(last - first + 1.0, 0.0).astype(np.int64)


def _pieces(x0, y0, x1, y1, pid, width: int):
    """The edges cut at every integer x and y: pieces inside one pixel cell each, as
    (row, col, dy, area, polygon, x0, y0, x1, y1) with ``area = dy * (1 - f)``, f the mean x
    across the cell."""
    fy, ny = _crossings(np.minimum(y0, y1), np.maximum(y0, y1))
    fx, nx = _crossings(np.minimum(x0, x1), np.maximum(x0, x1))
    ncut = nx + ny
    parts = [np.flatnonzero(ncut == 0)]  # pieces already
    ta_l, tb_l, own_l = [], [], []
    few = np.flatnonzero((ncut >= 1) & (ncut <= 2))
    if len(few):  # most cut edges cross one or two grid lines: no sorting
        dx, dy = x1[few] - x0[few], y1[few] - y0[few]
        with np.errstate(divide="ignore", invalid="ignore"):
            ty = np.where(ny[few] > 0, (fy[few] - y0[few]) / dy, np.nan)
            ty2 = np.where(ny[few] > 1, (fy[few] + 1.0 - y0[few]) / dy, np.nan)
            tx = np.where(nx[few] > 0, (fx[few] - x0[few]) / dx, np.nan)
            tx2 = np.where(nx[few] > 1, (fx[few] + 1.0 - x0[few]) / dx, np.nan)
        t = np.sort(np.clip(np.column_stack([ty, ty2, tx, tx2]), 0.0, 1.0), axis=1)[:, :2]  # NaN last
        one = ncut[few] == 1
        t[one, 1] = 1.0
        bounds = np.column_stack([np.zeros(len(few)), t, np.ones(len(few))])
        k = np.where(one, 2, 3)
        own = np.repeat(few, k)
        local = np.arange(int(k.sum())) - np.repeat(np.cumsum(k) - k, k)
        row = np.repeat(np.arange(len(few)), k)
        ta_l.append(bounds[row, local])
        tb_l.append(bounds[row, local + 1])
        own_l.append(own)
    many = np.flatnonzero(ncut > 2)
    if len(many):  # long edges: all their crossings, sorted along the edge
        X0, Y0, DX, DY = x0[many], y0[many], x1[many] - x0[many], y1[many] - y0[many]
        nyc, nxc = ny[many], nx[many]
        ey = np.repeat(np.arange(len(many)), nyc)
        ky = fy[many][ey] + (np.arange(len(ey)) - np.repeat(np.cumsum(nyc) - nyc, nyc))
        ex = np.repeat(np.arange(len(many)), nxc)
        kx = fx[many][ex] + (np.arange(len(ex)) - np.repeat(np.cumsum(nxc) - nxc, nxc))
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.concatenate([(ky - Y0[ey]) / DY[ey], (kx - X0[ex]) / DX[ex]])
        m = len(many)
        owner = np.concatenate([ey, ex, np.arange(m), np.arange(m)])
        t = np.concatenate([np.clip(t, 0.0, 1.0), np.zeros(m), np.ones(m)])
        order = np.lexsort((t, owner))
        t, owner = t[order], owner[order]
        same = owner[1:] == owner[:-1]
        ta_l.append(t[:-1][same])
        tb_l.append(t[1:][same])
        own_l.append(many[owner[:-1][same]])
    if own_l:
        ta, tb, own = np.concatenate(ta_l), np.concatenate(tb_l), np.concatenate(own_l)
        dx, dy = x1[own] - x0[own], y1[own] - y0[own]
        whole = parts[0]
        x0, y0, x1, y1, pid = (np.concatenate([x0[whole], x0[own] + ta * dx]),
                               np.concatenate([y0[whole], y0[own] + ta * dy]),
                               np.concatenate([x1[whole], x0[own] + tb * dx]),
                               np.concatenate([y1[whole], y0[own] + tb * dy]),
                               np.concatenate([pid[whole], pid[own]]))
    dy = y1 - y0
    xm = 0.5 * (x0 + x1)
    col = np.floor(xm)
    row = np.floor(0.5 * (y0 + y1)).astype(np.int64)
    area = dy * (1.0 - (xm - col))
    keep = (dy != 0) & (col < width)
    return (row[keep], col.astype(np.int64)[keep], dy[keep], area[keep], pid[keep],
            x0[keep], y0[keep], x1[keep], y1[keep])


def coverage(xy: np.ndarray, counts: np.ndarray, group: np.ndarray, width: int, height: int,
             band_rows: int = BAND_ROWS):
    """Exact area coverage of closed polygons, nonzero rule, united per group.

    ``xy`` (N, 2) px, y down, pixel (i, j) spanning [j, j+1] x [i, i+1]: the polygons one after
    the other, polygon k ``counts[k]`` points long (not repeating its first); ``group`` (K,)
    its group (int >= 0).
    Yields per band of rows ``(pixel, group, cov)``: flat pixel indices ``row * width + col``,
    sorted by (pixel, group), each pair once, with 0 < cov <= 1.
    """
    xy = np.asarray(xy, np.float64).reshape(-1, 2)
    counts = np.asarray(counts, np.int64)
    group = np.asarray(group, np.int64)
    good = counts >= 3
    if not good.all():
        xy = xy[np.repeat(good, counts)]
        counts, group = counts[good], group[good]
    if len(counts) == 0 or width <= 0 or height <= 0:
        return
    finite = np.isfinite(xy).all(axis=1)
    if not finite.all():
        bad = np.zeros(len(counts), bool)
        bad[np.repeat(np.arange(len(counts)), counts)[~finite]] = True
        keep = np.repeat(~bad, counts)
        xy, counts, group = xy[keep], counts[~bad], group[~bad]
        if len(counts) == 0:
            return
    starts = np.cumsum(counts) - counts
    row, col, dy, area, pid, *ends = _pieces(*_clip(*_edges(xy, starts, counts), width, height), width)
    if len(row) == 0:
        return
    W = width + 1
    band = row // band_rows
    npoly = len(counts)
    key = ((band * npoly + pid) * band_rows + (row - band * band_rows)) * W + col
    order = np.argsort(key, kind="stable")
    key, dy, area = key[order], dy[order], area[order]
    ends = np.column_stack([e[order] for e in ends])
    span_key = band_rows * W * npoly  # one band's key range
    bkey = key // span_key
    cuts = np.flatnonzero(np.r_[True, bkey[1:] != bkey[:-1], True])
    for lo, hi in zip(cuts[:-1].tolist(), cuts[1:].tolist()):
        got = _sweep(key[lo:hi], dy[lo:hi], area[lo:hi], ends[lo:hi], group, npoly, band_rows, width)
        if len(got[0]):
            yield got


def _sweep(pkey, dy, area, ends, group, npoly, band_rows, width):
    """(pixel, group, cov) of one band from its pieces, sorted by key."""
    W = width + 1
    first = np.flatnonzero(np.r_[True, pkey[1:] != pkey[:-1]])
    key = pkey[first]
    cov = np.add.reduceat(dy, first)
    area = np.add.reduceat(area, first)
    col = key % W
    prow = key // W  # ((band * npoly + poly) * band_rows + row_in_band)
    row_in_band = prow % band_rows
    bp = prow // band_rows
    poly = bp % npoly
    band = bp // npoly
    row = band * band_rows + row_in_band
    gstart = np.r_[True, prow[1:] != prow[:-1]]
    cs = np.cumsum(cov)
    before = cs - cov
    gidx = np.flatnonzero(gstart)
    glen = np.diff(np.r_[gidx, len(key)])
    before = before - np.repeat(before[gidx], glen)
    value = np.minimum(np.abs(before + area), 1.0)
    # the pixels between one cell of a row and the next (or the row's end) are covered as
    # far as the outline's winding reaches down the row: fully inside, partly on a row where
    # the polygon starts or ends
    wind = np.minimum(np.abs(before + cov), 1.0)
    succ = np.r_[~gstart[1:], False]  # cell i has a successor in its row
    nxt = np.where(succ, np.r_[col[1:], 0], width)
    span = np.where(wind > 1e-9, np.maximum(nxt - col - 1, 0), 0)
    ci = np.flatnonzero(value > 1e-9)
    si = np.flatnonzero(span > 0)
    n = span[si]
    rep = np.repeat(si, n)
    off = np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n)
    src = np.concatenate([ci, rep])  # the cell each contribution comes from
    pcol = np.concatenate([col[ci], col[rep] + 1 + off])
    pix = row[src] * width + pcol
    val = np.concatenate([value[ci], wind[rep]])
    if len(pix) == 0:
        return pix, pix, val
    ngroup = int(group.max()) + 1
    k2 = pix * ngroup + group[poly[src]]
    order = np.argsort(k2, kind="stable")
    k2, val, src, pcol = k2[order], val[order], src[order], pcol[order]
    u = np.flatnonzero(np.r_[True, k2[1:] != k2[:-1]])
    cnt = np.diff(np.r_[u, len(k2)])
    best = np.maximum.reduceat(val, u)
    # several polygons of one group share a pixel none of them covers (the runs of a stroke
    # meeting at a joint): their union, not the largest of them
    clash = np.flatnonzero((cnt > 1) & (best < 1.0 - 1e-12))
    if len(clash):
        m = cnt[clash]
        pair = np.repeat(u[clash], m) + (np.arange(int(m.sum())) - np.repeat(np.cumsum(m) - m, m))
        cell_key = (prow[src[pair]]) * W + pcol[pair]
        crow = (k2[u[clash]] // ngroup) // width
        union = _union(np.repeat(np.arange(len(clash)), m), cell_key, crow, pkey, dy, ends, W)
        best[clash] = np.maximum(best[clash], union)  # never below its largest part (exact)
    k2 = k2[u]
    return k2 // ngroup, k2 % ngroup, best


UNION_ROWS = 16  # sub-rows sampled where several polygons of a group share a pixel


def _union(conflict, cell_key, crow, pkey, dy, ends, W):
    """Covered share of pixels where several polygons of one group overlap, by the nonzero rule:
    on UNION_ROWS sub-rows of the pixel the exact length inside any polygon (the winding number
    of all of them together is not zero), averaged.

    ``conflict`` (P,): the pixel of each (pixel, polygon) pair, 0..C-1 ascending; ``cell_key``
    (P,): the piece key of that polygon's cell there; ``crow`` (C,) the pixels' rows;
    ``pkey``, ``dy``, ``ends``: the band's pieces, sorted by key."""
    S = UNION_ROWS
    nconf = len(crow)
    col = cell_key % W
    row_key = cell_key - col
    lo = np.searchsorted(pkey, row_key)       # the polygon's pieces in this row ...
    mid = np.searchsorted(pkey, cell_key)     # ... left of the pixel
    hi = np.searchsorted(pkey, cell_key + 1)  # ... in the pixel
    x0, y0, x1, y1 = ends.T

    def expand(a, b):
        n = b - a
        owner = np.repeat(np.arange(len(a)), n)
        return owner, np.repeat(a, n) + (np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n))

    def subrows(i, r):
        """Sub-rows [s0, s1) whose centre r + (s + 0.5) / S a piece crosses (half open)."""
        ya, yb = np.minimum(y0[i], y1[i]) - r, np.maximum(y0[i], y1[i]) - r
        return (np.clip(np.ceil(ya * S - 0.5), 0, S).astype(np.int64),
                np.clip(np.ceil(yb * S - 0.5), 0, S).astype(np.int64))

    # winding on the pixel's left side, per sub-row: the pieces left of it crossing the sub-row
    owner, i = expand(lo, mid)
    left = np.zeros(nconf * (S + 1))
    if len(i):
        s0, s1 = subrows(i, crow[conflict[owner]])
        sg = np.sign(dy[i])
        at = conflict[owner] * (S + 1)
        left = np.bincount(np.concatenate([at + s0, at + s1]), np.concatenate([sg, -sg]), nconf * (S + 1))
    left = np.cumsum(left.reshape(nconf, S + 1), axis=1)[:, :S]
    # crossings inside the pixel
    owner, i = expand(mid, hi)
    s0, s1 = subrows(i, crow[conflict[owner]])
    k, s = expand(s0, s1)
    i, owner = i[k], owner[k]
    c = conflict[owner]
    c0 = col[owner].astype(np.float64)
    ys = crow[c] + (s + 0.5) / S
    t = (ys - y0[i]) / (y1[i] - y0[i])
    x = np.clip(x0[i] + t * (x1[i] - x0[i]), c0, c0 + 1.0) - c0
    sg = np.sign(dy[i])
    # per (pixel, sub-row): the length where the winding is not zero, events in x order
    g = c * S + s
    order = np.argsort(g + 0.5 * x)  # by sub-row, then x (0 <= x <= 1)
    g, x, sg = g[order], x[order], sg[order]
    w0 = left.reshape(-1)
    inside = np.where(w0 != 0, 1.0, 0.0)  # sub-rows without crossings
    if len(g):
        start = np.flatnonzero(np.r_[True, g[1:] != g[:-1]])
        n = np.diff(np.r_[start, len(g)])
        wind = w0[g] + (np.cumsum(sg) - np.repeat((np.cumsum(sg) - sg)[start], n))
        nx = np.r_[x[1:], 1.0]
        nx[start[1:] - 1] = 1.0
        length = np.where(wind != 0, nx - x, 0.0)
        head = np.where(w0[g[start]] != 0, x[start], 0.0)
        inside[g[start]] = head + np.add.reduceat(length, start)
    return np.minimum(inside.reshape(nconf, S).mean(axis=1), 1.0)


def capsule_polygons(p0: np.ndarray, p1: np.ndarray, r: np.ndarray, tolerance: float = 0.02):
    """Outlines of capsules (round-capped segments p0-p1 of radius r, a disc when p0 == p1),
    all at once: (xy, starts, counts), arcs with chord error <= tolerance."""
    p0, p1, r = np.asarray(p0, np.float64), np.asarray(p1, np.float64), np.asarray(r, np.float64)
    d = p1 - p0
    length = np.hypot(d[:, 0], d[:, 1])
    ang = np.where(length > 0, np.arctan2(d[:, 1], d[:, 0]), 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        step = 2.0 * np.arccos(np.clip(1.0 - tolerance / r, -1.0, 1.0))
    step = np.where(np.isfinite(step) & (step > 0), np.minimum(step, math.pi / 2), math.pi / 2)
    k = np.maximum(np.ceil(math.pi / step).astype(np.int64), 2) + 1  # points per half circle
    counts = 2 * k
    starts = np.cumsum(counts) - counts
    total = int(counts.sum())
    cap = np.repeat(np.arange(len(r)), counts)
    local = np.arange(total) - starts[cap]
    kk = k[cap]
    end = local >= kk  # second half: round the far end
    j = np.where(end, local - kk, local)
    theta = ang[cap] + np.where(end, -0.5 * math.pi, 0.5 * math.pi) + math.pi * j / (kk - 1)
    c = np.where(end[:, None], p1[cap], p0[cap])
    rr = r[cap]
    xy = np.column_stack([c[:, 0] + rr * np.cos(theta), c[:, 1] + rr * np.sin(theta)])
    return xy, starts, counts
