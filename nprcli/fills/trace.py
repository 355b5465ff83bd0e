"""Marching squares on image-space fields sampled at pixel centres, chained into polylines.

A field V (H, W) is sampled at pixel centres (x = j + 0.5, y = i + 0.5). The iso-line V = 0 is
cut into one segment per cell crossing, oriented so the region V > 0 is always on the same side,
so segments chain head to tail through the cell edges they share: closed loops (regions) or open
chains (iso-lines that end where ``valid`` cells end).
"""

from __future__ import annotations

import numpy as np

# corners in clockwise order (image y down): tl, tr, br, bl; edge k joins corner k and k + 1:
# 0 top, 1 right, 2 bottom, 3 left
_CORNERS = ((0, 0), (0, 1), (1, 1), (1, 0))


def _case_pairs(case: int, centre_inside: bool):
    inside = [(case >> k) & 1 for k in range(4)]
    exits = [k for k in range(4) if inside[k] and not inside[(k + 1) % 4]]     # in -> out along edge k
    entries = [k for k in range(4) if not inside[k] and inside[(k + 1) % 4]]   # out -> in along edge k
    if not exits:
        return []
    # pair each inside run's exit with its own entry (the entry preceding the run)
    pairs = []
    for x in exits:
        k = x
        while k not in entries:          # walk back over the run to the edge it was entered by
            k = (k - 1) % 4
        pairs.append((x, k))
    if len(pairs) == 2 and centre_inside:  # saddle joined through the centre
        (x0, n0), (x1, n1) = pairs
        pairs = [(x0, n1), (x1, n0)]
    return pairs


_TABLE = {(c, s): _case_pairs(c, s) for c in range(16) for s in (False, True)}


def iso_segments(field: np.ndarray, valid: np.ndarray | None = None):
    """Oriented segments of field == 0. valid: (H-1, W-1) cells to use (None = all).

    Returns (from_edge (S,), to_edge (S,), p0 (S, 2), p1 (S, 2)) with edge ids unique over the
    grid and points in pixel coordinates."""
    v = np.asarray(field, np.float64)
    h, w = v.shape
    corners = [v[:-1, :-1], v[:-1, 1:], v[1:, 1:], v[1:, :-1]]
    case = sum((c > 0).astype(np.int64) << k for k, c in enumerate(corners))
    centre = (sum(corners) / 4.0) > 0
    active = (case > 0) & (case < 15)
    if valid is not None:
        active &= valid
    ii, jj = np.nonzero(active)
    cs, cc = case[ii, jj], centre[ii, jj]
    fr, to, cell_i, cell_j = [], [], [], []
    for (c, s), pairs in _TABLE.items():
        if not pairs:
            continue
        sel = np.flatnonzero((cs == c) & (cc == s))
        if len(sel) == 0:
            continue
        for a, b in pairs:
            fr.append(np.full(len(sel), a))
            to.append(np.full(len(sel), b))
            cell_i.append(ii[sel])
            cell_j.append(jj[sel])
    if not fr:
        z = np.zeros(0, np.int64)
        return z, z, np.zeros((0, 2)), np.zeros((0, 2))
    fr, to = np.concatenate(fr), np.concatenate(to)
    ci, cj = np.concatenate(cell_i), np.concatenate(cell_j)
    order = np.lexsort((to, fr, cj, ci))   # deterministic order
    fr, to, ci, cj = fr[order], to[order], ci[order], cj[order]

    def edge(e, i, j):
        """Global id and point of cell edge e of cell (i, j)."""
        ca = np.array([_CORNERS[k] for k in range(4)])
        a = ca[e]
        b = ca[(e + 1) % 4]
        ia, ja = i + a[:, 0], j + a[:, 1]
        ib, jb = i + b[:, 0], j + b[:, 1]
        va, vb = v[ia, ja], v[ib, jb]
        t = va / np.where(va - vb == 0, 1e-300, va - vb)
        t = np.clip(t, 0.0, 1.0)
        x = ja + t * (jb - ja) + 0.5
        y = ia + t * (ib - ia) + 0.5
        horizontal = ia == ib
        lo_i, lo_j = np.minimum(ia, ib), np.minimum(ja, jb)
        ident = np.where(horizontal, lo_i * w + lo_j, h * w + lo_i * w + lo_j)
        return ident, np.stack([x, y], axis=1)

    id0, p0 = edge(fr, ci, cj)
    id1, p1 = edge(to, ci, cj)
    return id0, id1, p0, p1


def chain(from_edge, to_edge, p0, p1):
    """Chain oriented segments into polylines. Returns a list of (points (N, 2), closed)."""
    n = len(from_edge)
    if n == 0:
        return []
    order = np.argsort(from_edge, kind="stable")
    sorted_from = from_edge[order]
    pos = np.searchsorted(sorted_from, to_edge)
    pos_c = np.minimum(pos, n - 1)
    nxt = np.where(sorted_from[pos_c] == to_edge, order[pos_c], -1)
    has_prev = np.zeros(n, bool)
    has_prev[nxt[nxt >= 0]] = True
    used = np.zeros(n, bool)
    out = []
    nxt_l = nxt.tolist()
    starts = [int(k) for k in np.flatnonzero(~has_prev)] + list(range(n))
    for s in starts:
        if used[s]:
            continue
        idx = []
        k = s
        while k >= 0 and not used[k]:
            used[k] = True
            idx.append(k)
            k = nxt_l[k]
        closed = k == s
        idx = np.asarray(idx)
        pts = np.vstack([p0[idx], p1[idx[-1]][None]])
        if closed:
            pts[-1] = pts[0]
        out.append((pts, closed))
    return out


def region_loops(inside: np.ndarray):
    """Closed loops around the region inside > 0 (padded so every loop closes)."""
    f = np.pad(np.asarray(inside, np.float64), 1, constant_values=-1.0)
    loops = chain(*iso_segments(f))
    return [(pts - 1.0, closed) for pts, closed in loops]
