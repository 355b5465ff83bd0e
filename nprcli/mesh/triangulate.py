"""Triangulating planar polygons with holes: ear clipping with hole bridging.

The holes are first joined to the outer ring by bridges (Eberly's construction, as in mapbox's
earcut: a ray from each hole's leftmost point to the left finds the outer edge it meets, and
the visible vertex of least angle to the ray is joined to it), which makes one weakly simple
ring. Ears are then clipped in rounds: every convex vertex whose triangle holds no reflex vertex
is an ear, and a set of ears no two of which are neighbours is clipped at once (the triangles of
two ears that are not neighbours never overlap, so each stays an ear).

No vertex is ever dropped, not even a collinear one: the caps of a section share their ring's
vertices with the cut faces, and a dropped vertex would leave a T-junction (an open edge) in a
mesh that has to stay closed. A collinear vertex is simply never an ear itself; its neighbours'
ears take it in.
"""

from __future__ import annotations

import numpy as np

COLLINEAR_RELATIVE = 1e-12   # |cross| below this times the ring's squared size: a straight turn
CHUNK = 4_000_000            # ear/blocker pairs tested at once


def signed_area(xy: np.ndarray) -> float:
    """Signed area of the closed ring (N, 2) (positive counter-clockwise)."""
    x, y = xy[:, 0], xy[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def point_in_ring(p: np.ndarray, ring: np.ndarray) -> np.ndarray:
    """(K,) even-odd inside test of points p (K, 2) against the closed ring (N, 2)."""
    a, b = ring, np.roll(ring, -1, axis=0)
    py = p[:, None, 1]
    straddle = (a[None, :, 1] > py) != (b[None, :, 1] > py)
    dy = np.where(straddle, b[:, 1] - a[:, 1], 1.0)
    x = a[None, :, 0] + (py - a[None, :, 1]) * (b[:, 0] - a[:, 0]) / dy
    return (np.count_nonzero(straddle & (x > p[:, None, 0]), axis=1) % 2) == 1


def triangulate(outer: np.ndarray, holes: list[np.ndarray]) -> tuple[np.ndarray, int]:
    """Triangles of the polygon ``outer`` (N, 2), counter-clockwise, minus ``holes`` [(M, 2)],
    clockwise, none touching another or the outer ring except at vertices.

    Returns ((T, 3) indices into the rows of outer and the holes stacked in order, all
    counter-clockwise; the number of ears that had to be forced because no clean one was
    left (0 for a proper polygon))."""
    pts = np.concatenate([outer] + list(holes)) if holes else np.asarray(outer, np.float64)
    pts = np.asarray(pts, np.float64)
    if len(pts) < 3:
        return np.zeros((0, 3), np.int64), 0
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    size = float(np.max(hi - lo)) or 1.0
    local = (pts - 0.5 * (lo + hi)) / size      # scale-free: eps below is relative
    ring = list(range(len(outer)))
    starts = np.cumsum([len(outer)] + [len(h) for h in holes])
    hole_rings = [list(range(a, a + len(h))) for a, h in zip(starts[:-1], holes)]
    ring = _bridge_holes(local, ring, hole_rings)
    return _clip_ears(local, np.array(ring, np.int64))


# ------------------------------------------------------------------ hole bridging ---

def _cross(p, q, r) -> float:
    """(q - p) x (r - q): > 0 for a left (counter-clockwise) turn."""
    return (q[0] - p[0]) * (r[1] - q[1]) - (q[1] - p[1]) * (r[0] - q[0])


def _bridge_holes(xy: np.ndarray, ring: list[int], holes: list[list[int]]) -> list[int]:
    """The outer ring with every hole spliced in by a bridge, holes taken left to right."""
    order = sorted(range(len(holes)), key=lambda k: (xy[holes[k], 0].min(), k))
    for k in order:
        h = holes[k]
        if len(h) < 3:
            continue
        at = min(range(len(h)), key=lambda i: (xy[h[i], 0], xy[h[i], 1]))
        h = h[at:] + h[:at]                     # the hole from its leftmost point
        m = _hole_bridge(xy, ring, h[0])
        if m is None:
            continue
        ring = ring[:m + 1] + h + [h[0], ring[m]] + ring[m + 1:]
    return ring


def _hole_bridge(xy: np.ndarray, ring: list[int], hole: int) -> int | None:
    """Position in ``ring`` of the vertex the hole vertex ``hole`` is bridged to (earcut's
    findHoleBridge, in counter-clockwise terms)."""
    p = xy[ring]
    q = np.roll(p, -1, axis=0)
    hx, hy = xy[hole]
    down = (hy <= p[:, 1]) & (hy >= q[:, 1]) & (q[:, 1] != p[:, 1])   # edges facing the hole's left
    if not down.any():
        return None
    dy = np.where(down, q[:, 1] - p[:, 1], 1.0)
    x = np.where(down, p[:, 0] + (hy - p[:, 1]) * (q[:, 0] - p[:, 0]) / dy, -np.inf)
    x = np.where(x <= hx, x, -np.inf)
    e = int(np.argmax(x))
    qx = float(x[e])
    if not np.isfinite(qx):
        return None
    n = len(ring)
    m = e if p[e, 0] < q[e, 0] else (e + 1) % n
    if qx == hx:
        return m
    mx, my = xy[ring[m]]
    best, tan_min = m, np.inf
    ax, bx = (hx, qx) if hy < my else (qx, hx)
    for i in range(n):                          # reflex vertices inside (hole, hit, m) shadow m
        px, py = p[i]
        if not (hx >= px >= mx and hx != px):
            continue
        if not _in_triangle((ax, hy), (mx, my), (bx, hy), (px, py)):
            continue
        tan = abs(hy - py) / (hx - px)
        prev, nxt = xy[ring[i - 1]], xy[ring[(i + 1) % n]]
        closer = tan < tan_min or (tan == tan_min and px > xy[ring[best], 0])
        if closer and _locally_inside(prev, p[i], nxt, xy[hole]):
            best, tan_min = i, tan
    return best


def _in_triangle(a, b, c, p) -> bool:
    """p inside or on the triangle a, b, c (either winding, as earcut's pointInTriangle)."""
    return ((c[0] - p[0]) * (a[1] - p[1]) >= (a[0] - p[0]) * (c[1] - p[1])
            and (a[0] - p[0]) * (b[1] - p[1]) >= (b[0] - p[0]) * (a[1] - p[1])
            and (b[0] - p[0]) * (c[1] - p[1]) >= (c[0] - p[0]) * (b[1] - p[1]))


def _locally_inside(prev, a, nxt, b) -> bool:
    """The diagonal a -> b leaves a into the polygon's interior angle at a."""
    if _cross(prev, a, nxt) > 0:               # convex corner
        return _cross(a, b, nxt) <= 0 and _cross(a, prev, b) <= 0
    return _cross(a, b, prev) > 0 or _cross(a, nxt, b) > 0


# -------------------------------------------------------------------- ear clipping ---

def _clip_ears(xy: np.ndarray, ring: np.ndarray) -> tuple[np.ndarray, int]:
    eps = COLLINEAR_RELATIVE
    tris: list[np.ndarray] = []
    forced = 0
    while len(ring) > 3:
        p = xy[ring]
        a, c = np.roll(p, 1, axis=0), np.roll(p, -1, axis=0)
        turn = (p[:, 0] - a[:, 0]) * (c[:, 1] - p[:, 1]) - (p[:, 1] - a[:, 1]) * (c[:, 0] - p[:, 0])
        convex = turn > eps
        if not convex.any():
            break                               # all straight: what is left has no area
        ear = convex.copy()
        blockers = np.flatnonzero(~convex)
        cand = np.flatnonzero(convex)
        if len(blockers):
            ear[cand] = ~_blocked(p, a, c, cand, blockers)
        if not ear.any():                       # no clean ear (a self-touching ring): force one
            forced += 1
            ear[:] = False
            ear[cand[int(np.argmax(turn[cand]))]] = True
        ear = _independent(ear)
        k = np.flatnonzero(ear)
        n = len(ring)
        tris.append(np.stack([ring[(k - 1) % n], ring[k], ring[(k + 1) % n]], axis=1))
        ring = ring[~ear]
    if len(ring) == 3:
        p = xy[ring]
        if _cross(p[0], p[1], p[2]) > eps:
            tris.append(ring[None])
    out = np.concatenate(tris) if tris else np.zeros((0, 3), np.int64)
    return out.astype(np.int64), forced


def _blocked(p, a, c, cand, blockers) -> np.ndarray:
    """(len(cand),) True where some blocker lies in (or on) the ear triangle (a, p, c) of a
    candidate, other than at one of the triangle's own corners."""
    out = np.zeros(len(cand), bool)
    step = max(1, CHUNK // max(len(blockers), 1))
    q = p[blockers]                                          # (B, 2)
    for s in range(0, len(cand), step):
        k = cand[s:s + step]
        A, P, C = a[k][:, None], p[k][:, None], c[k][:, None]   # (K, 1, 2)
        Q = q[None]
        d1 = _edge_side(A, P, Q)
        d2 = _edge_side(P, C, Q)
        d3 = _edge_side(C, A, Q)
        inside = (d1 >= 0) & (d2 >= 0) & (d3 >= 0)
        corner = (np.all(Q == A, axis=2) | np.all(Q == P, axis=2) | np.all(Q == C, axis=2))
        out[s:s + step] = (inside & ~corner).any(axis=1)
    return out


def _edge_side(a, b, q):
    """(b - a) x (q - a): >= 0 when q is left of (or on) a -> b."""
    return (b[..., 0] - a[..., 0]) * (q[..., 1] - a[..., 1]) - (b[..., 1] - a[..., 1]) * (q[..., 0] - a[..., 0])


def _independent(ear: np.ndarray) -> np.ndarray:
    """A subset of the ring positions ``ear`` with no two neighbours (every other of each run,
    the ring closing around)."""
    n = len(ear)
    if ear.all():
        keep = np.zeros(n, bool)
        keep[0:n - 1:2] = True                  # an odd ring keeps its last vertex
        return keep
    shift = int(np.flatnonzero(~ear)[0])        # start the scan after a non-ear: no wrap
    e = np.roll(ear, -shift)
    run_start = np.concatenate([[True], ~e[:-1]]) & e
    idx = np.arange(n)
    first = np.maximum.accumulate(np.where(run_start, idx, 0))
    keep = e & ((idx - first) % 2 == 0)
    return np.roll(keep, shift)
