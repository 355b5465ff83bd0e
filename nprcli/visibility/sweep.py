"""2D segment intersections by a sweep over x, and a brute-force reference.

The sweep sorts segments by their left end and moves a vertical line across the image; a
segment is active while the line is inside its x-extent, and only active segments whose
y-extents also overlap are tested exactly. Every pair that a sweep-line over interval events
would report is generated in one vectorized pass (``searchsorted`` gives each segment the run
of later-starting segments that begin before it ends), so the cost is O(n log n + p) for p
x-overlapping pairs instead of O(n²).

Exact tests use orientation predicates with a tolerance ``tol`` in pixels: near-parallel and
collinear segments report the ends of their overlap, touching ends (T-junctions) count.
"""

from __future__ import annotations

import numpy as np

from nprcli import jit

CHUNK = 1 << 20
SWEEP_JIT_SEGMENTS = 20_000  # from here the candidates come from the compiled sweep


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def candidate_pairs(a: np.ndarray, b: np.ndarray, tol: float):
    """Yield (i, j) index arrays (i < j in sweep order) of segments whose boxes overlap."""
    xmin = np.minimum(a[:, 0], b[:, 0]) - tol
    xmax = np.maximum(a[:, 0], b[:, 0]) + tol
    ymin = np.minimum(a[:, 1], b[:, 1]) - tol
    ymax = np.maximum(a[:, 1], b[:, 1]) + tol
    order = np.argsort(xmin, kind="stable")
    xs = xmin[order]
    stop = np.searchsorted(xs, xmax[order], side="right")      # active run of each segment
    count = stop - np.arange(len(order)) - 1
    count = np.maximum(count, 0)
    ymin_s, ymax_s = ymin[order], ymax[order]
    k = jit.kernels("sweep", len(order), minimum=SWEEP_JIT_SEGMENTS)
    if k is not None:
        yield from _compiled_pairs(k, order, stop, ymin_s, ymax_s)
        return
    start = 0
    n = len(order)
    while start < n:
        # take as many sweep positions as fit in one chunk of pairs
        csum = np.cumsum(count[start:])
        end = start + max(1, int(np.searchsorted(csum, CHUNK, side="right")))
        c = count[start:end]
        i = np.repeat(np.arange(start, end), c)
        first = np.repeat(np.cumsum(c) - c, c)
        j = i + 1 + (np.arange(len(i)) - first)
        keep = (ymin_s[j] <= ymax_s[i]) & (ymin_s[i] <= ymax_s[j])
        yield order[i[keep]], order[j[keep]]
        start = end


def _compiled_pairs(k, order, stop, ymin_s, ymax_s):
    """``candidate_pairs``'s pairs from the compiled sweep, CHUNK at a time (the same pairs
    in the same order, without the x-overlapping pairs the y test drops)."""
    out_i, out_j = np.empty(CHUNK, np.int64), np.empty(CHUNK, np.int64)
    i = j = 0
    while i < len(order):
        n, i, j = k.overlapping(stop, ymin_s, ymax_s, i, j, out_i, out_j)
        if n:
            yield order[out_i[:n]], order[out_j[:n]]


def all_pairs(n: int):
    """Yield every (i, j), i < j: the brute-force reference."""
    idx = np.arange(n)
    rows_per_chunk = max(1, CHUNK // max(n, 1))
    for s in range(0, n, rows_per_chunk):
        i = np.repeat(idx[s:s + rows_per_chunk], n)
        j = np.tile(idx, min(rows_per_chunk, n - s))
        keep = j > i
        yield i[keep], j[keep]


def intersect_pairs(a: np.ndarray, b: np.ndarray, i: np.ndarray, j: np.ndarray, tol: float):
    """Exact tests of candidate pairs.

    a, b: (M, 2) segment ends; i, j: candidate index arrays. Returns (ii, jj, ti, tj): for each
    intersection the two segments and the parameters in [0, 1] along each. A collinear overlap
    gives up to four rows (each segment split where the other one ends).
    """
    p, r = a[i], b[i] - a[i]
    q, s = a[j], b[j] - a[j]
    qp = q - p
    den = _cross(r, s)
    lr = np.hypot(r[:, 0], r[:, 1])
    ls = np.hypot(s[:, 0], s[:, 1])
    lr_safe, ls_safe = np.maximum(lr, 1e-300), np.maximum(ls, 1e-300)
    # distances of each segment's ends from the other's line
    dq = _cross(r, qp) / lr_safe              # q from line i
    dq2 = _cross(r, qp + s) / lr_safe         # q + s from line i
    dp = -_cross(s, qp) / ls_safe             # p from line j
    dp2 = _cross(s, p + r - q) / ls_safe      # p + r from line j
    parallel = np.abs(den) <= 1e-12 * lr_safe * ls_safe
    collinear = parallel & (np.abs(dq) <= tol) & (np.abs(dq2) <= tol) & (lr > 0) & (ls > 0)
    # proper and touching crossings: each segment's ends on opposite sides (within tol)
    straddle_i = ((dq <= tol) & (dq2 >= -tol)) | ((dq >= -tol) & (dq2 <= tol))
    straddle_j = ((dp <= tol) & (dp2 >= -tol)) | ((dp >= -tol) & (dp2 <= tol))
    general = ~parallel & straddle_i & straddle_j
    den_safe = np.where(general, den, 1.0)
    t = _cross(qp, s) / den_safe
    u = _cross(qp, r) / den_safe
    ti_tol, tj_tol = tol / lr_safe, tol / ls_safe
    general &= (t >= -ti_tol) & (t <= 1 + ti_tol) & (u >= -tj_tol) & (u <= 1 + tj_tol)
    out_i, out_j = [i[general]], [j[general]]
    out_t, out_u = [np.clip(t[general], 0, 1)], [np.clip(u[general], 0, 1)]
    if collinear.any():
        c = np.flatnonzero(collinear)
        rr = np.einsum("ij,ij->i", r[c], r[c])
        ss = np.einsum("ij,ij->i", s[c], s[c])
        tq0 = np.einsum("ij,ij->i", qp[c], r[c]) / rr            # j's ends along i
        tq1 = tq0 + np.einsum("ij,ij->i", s[c], r[c]) / rr
        up0 = -np.einsum("ij,ij->i", qp[c], s[c]) / ss           # i's ends along j
        up1 = up0 + np.einsum("ij,ij->i", r[c], s[c]) / ss
        for tv, uv_from in ((tq0, 0.0), (tq1, 1.0)):
            ok = (tv > -ti_tol[c]) & (tv < 1 + ti_tol[c])
            out_i.append(i[c][ok])
            out_j.append(j[c][ok])
            out_t.append(np.clip(tv[ok], 0, 1))
            out_u.append(np.full(ok.sum(), uv_from))
        for uv, tv_from in ((up0, 0.0), (up1, 1.0)):
            ok = (uv > -tj_tol[c]) & (uv < 1 + tj_tol[c])
            out_i.append(i[c][ok])
            out_j.append(j[c][ok])
            out_t.append(np.full(ok.sum(), tv_from))
            out_u.append(np.clip(uv[ok], 0, 1))
    return (np.concatenate(out_i), np.concatenate(out_j), np.concatenate(out_t),
            np.concatenate(out_u))


def find_intersections(a: np.ndarray, b: np.ndarray, tol: float = 1e-6, skip=None,
                       brute_force: bool = False):
    """All intersections among segments (M, 2) a→b.

    skip(i, j) -> bool mask drops pairs that are known neighbours (consecutive pieces of one
    chain). Returns (ii, jj, ti, tj) sorted for determinism.
    """
    gen = all_pairs(len(a)) if brute_force else candidate_pairs(a, b, tol)
    parts = []
    for i, j in gen:
        if skip is not None and len(i):
            keep = ~skip(i, j)
            i, j = i[keep], j[keep]
        if len(i):
            parts.append(intersect_pairs(a, b, i, j, tol))
    if not parts:
        z = np.zeros(0)
        return z.astype(np.int64), z.astype(np.int64), z, z
    ii, jj, ti, tj = (np.concatenate(x) for x in zip(*parts))
    lo, hi = np.minimum(ii, jj), np.maximum(ii, jj)
    tl = np.where(ii <= jj, ti, tj)
    th = np.where(ii <= jj, tj, ti)
    order = np.lexsort((th, tl, hi, lo))
    return lo[order], hi[order], tl[order], th[order]


def collinear_pairs(a: np.ndarray, b: np.ndarray, ii: np.ndarray, jj: np.ndarray, tol: float):
    """The distinct (i, j) among reported intersections whose segments lie on one image line
    (within ``tol`` px) and overlap: coincident lines, where only the nearer may be drawn."""
    if len(ii) == 0:
        return ii, jj
    pair = np.unique(np.stack([ii, jj], axis=1), axis=0)
    i, j = pair[:, 0], pair[:, 1]
    r = b[i] - a[i]
    lr = np.maximum(np.hypot(r[:, 0], r[:, 1]), 1e-300)
    d0 = np.abs(_cross(r, a[j] - a[i])) / lr
    d1 = np.abs(_cross(r, b[j] - a[i])) / lr
    ok = (d0 <= tol) & (d1 <= tol)
    return i[ok], j[ok]
