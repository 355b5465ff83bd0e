"""Stroke strips: a stroke as a textured triangle mesh, and its rasterization for PNG output.

:func:`build_strip` turns a polyline with per-vertex full widths into a :class:`StripMesh`:

* body: one quad per segment between the left and right offsets of the centre line, with texture
  coordinates ``u`` along the stroke (arc length / (width x texture aspect), integrated so a
  tapered stroke keeps the texture's aspect ratio; monotone along the stroke) and ``v`` across it
  (0 on the left edge as seen on screen travelling along the stroke, 1 on the right);
* joins: at a vertex turning less than ``split_angle`` the offsets meet at a mitre point, the
  outer one (at most 1/cos(split_angle/2) = 1.15 half-widths out), the inner one *clamped* so
  its retraction along either neighbouring segment is at most half that segment: consecutive
  quads then never fold over, however thick the line and however short the segments.  At a
  sharper vertex the strip is *split*: each side ends flat and a round join (a pie slice) or a
  mitre / bevel wedge fills the gap on the outside of the corner;
* caps: round (half disk), square (half-width extension) or butt (nothing) at open ends.

Screen frame: pixels, y down.  The left normal of a direction (dx, dy) is (dy, -dx).

Joins are triangle fans from the vertex (v = 0.5) to the outer rim (v = the outer edge), with u
running round the corner; caps are fans whose texture coordinates are an affine function of
the position (u continuing past the end along the tangent, v across it).

:func:`textured_coverage` rasterizes many strips at once, in numpy: every triangle is
scan-converted (exact spans of sample centres per row from its barycentric coordinates), uv
interpolated barycentrically, and the texture sampled bilinearly from the mip level matching
the stroke width, all vectorized over the samples.  Where triangles overlap (joins, crossing
strokes) a sample keeps the most ink.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

_EPS = 1e-9
SPLIT_ANGLE = math.radians(60.0)
MITER_LIMIT = 4.0  # as SVG: mitre length / half-width
MIN_TEX_WIDTH = 1.0  # px: widths below this do not stretch the texture further along


@dataclass
class StripMesh:
    """Triangle mesh of one stroke.

    xy (V, 2) px; uv (V, 2): u along (in texture tiles), v across (0..1); width (V,) full width
    of the stroke at the station of each vertex; tris (T, 3) vertex indices, all with the same
    orientation (non-negative ``cross(b - a, c - a)``: clockwise on a y-down screen);
    groups: list of ``(kind, indices)`` drawn as one polygon each: ``("quad", [l0, l1, r1, r0])``
    (triangles (l0, l1, r1) and (l0, r1, r0)), ``("tri", [a, b, c])`` (joins) or
    ``("fan", [c, p0, p1, ...])`` whose uv is affine (caps).
    """

    xy: np.ndarray
    uv: np.ndarray
    width: np.ndarray
    tris: np.ndarray
    groups: list = field(default_factory=list)

    @property
    def n_quads(self) -> int:
        return sum(1 for g in self.groups if g[0] == "quad")


def _clean(xy, width):
    P = np.asarray(xy, np.float64).reshape(-1, 2)
    W = np.broadcast_to(np.asarray(width, np.float64).reshape(-1) if np.ndim(width) else width,
                        (len(P),)).astype(np.float64)
    ok = np.isfinite(P).all(axis=1) & np.isfinite(W)
    P, W = P[ok], np.maximum(W[ok], 0.0)
    if len(P) > 1:
        keep = np.r_[True, np.hypot(*np.diff(P, axis=0).T) > 1e-6]
        P, W = P[keep], W[keep]
    return P, W


def texcoord_u(xy: np.ndarray, width: np.ndarray, aspect: float, scale: float = 1.0,
               u0: float = 0.0) -> np.ndarray:
    """(N,) texture coordinate along a polyline: u = u0 + integral ds / (aspect * scale * w),
    w clamped below at MIN_TEX_WIDTH; monotone non-decreasing."""
    if len(xy) < 2:
        return np.full(len(xy), float(u0))
    ds = np.hypot(*np.diff(xy, axis=0).T)
    w = np.maximum(0.5 * (width[1:] + width[:-1]), MIN_TEX_WIDTH)
    return u0 + np.concatenate([[0.0], np.cumsum(ds / (aspect * scale * w))])


def stroke_offset(xy: np.ndarray) -> float:
    """A deterministic per-stroke texture offset in [0, 1) from its first point, so strokes do
    not all start on the same texture column."""
    if len(xy) == 0:
        return 0.0
    x, y = (float(c) for c in xy[0])
    return (math.sin(x * 12.9898 + y * 78.233) * 43758.5453) % 1.0


class _Builder:
    def __init__(self):
        self.xy: list = []
        self.uv: list = []
        self.w: list = []
        self.tris: list = []
        self.groups: list = []
        self.n = 0

    def add(self, xy, uv, w) -> np.ndarray:
        xy = np.asarray(xy, np.float64).reshape(-1, 2)
        idx = np.arange(self.n, self.n + len(xy))
        self.xy.append(xy)
        self.uv.append(np.asarray(uv, np.float64).reshape(-1, 2))
        self.w.append(np.broadcast_to(np.asarray(w, np.float64), (len(xy),)))
        self.n += len(xy)
        return idx

    def quads(self, L, R):
        """Quads between consecutive stations of index arrays L, R."""
        for i in range(len(L) - 1):
            self.groups.append(("quad", np.array([L[i], L[i + 1], R[i + 1], R[i]])))
        if len(L) > 1:
            a = np.stack([L[:-1], L[1:], R[1:]], 1)
            b = np.stack([L[:-1], R[1:], R[:-1]], 1)
            self.tris.append(np.stack([a, b], 1).reshape(-1, 3))

    def fan(self, center, tangent, u_c, r, w, rim):
        """A fan around ``center`` through the rim points (ordered along the polygon); uv affine:
        u continues along ``tangent``, v across it."""
        t = np.asarray(tangent, np.float64)
        t = t / max(np.hypot(*t), _EPS)
        n_left = np.array([t[1], -t[0]])
        pts = np.vstack([center, rim])
        d = pts - center
        u = u_c[0] + (d @ t) * u_c[1]
        v = 0.5 - (d @ n_left) / (2.0 * max(r, _EPS))
        idx = self.add(pts, np.column_stack([u, v]), w)
        self.groups.append(("fan", idx))
        c, rim_idx = idx[0], idx[1:]
        self.tris.append(np.column_stack([np.full(len(rim_idx) - 1, c), rim_idx[:-1], rim_idx[1:]]))

    def pie(self, center, u_c, du_px, v_edge, w, rim):
        """Triangles from ``center`` (v = 0.5) to consecutive rim points (v = ``v_edge``, the
        stroke's outer edge), u running along the rim: the texture turns round the corner.
        Each triangle is its own group (the map is affine per triangle only)."""
        rim = np.asarray(rim, np.float64)
        s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(rim, axis=0).T))])
        u = u_c + (s - 0.5 * s[-1]) * du_px
        pts = np.vstack([center, rim])
        uv = np.column_stack([np.r_[u_c, u], np.r_[0.5, np.full(len(rim), v_edge)]])
        idx = self.add(pts, uv, w)
        tri = np.column_stack([np.full(len(rim) - 1, idx[0]), idx[1:-1], idx[2:]])
        self.tris.append(tri)
        for t in tri:
            self.groups.append(("tri", t))

    def mesh(self) -> StripMesh:
        if self.n == 0:
            return StripMesh(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0), np.zeros((0, 3), np.int64))
        xy = np.vstack(self.xy)
        tris = np.vstack(self.tris).astype(np.int64) if self.tris else np.zeros((0, 3), np.int64)
        # one orientation for every triangle: clockwise on screen (cross >= 0 in y-down coords)
        if len(tris):
            a, b, c = xy[tris[:, 0]], xy[tris[:, 1]], xy[tris[:, 2]]
            cr = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
            flip = cr < 0
            tris[flip] = tris[flip][:, [0, 2, 1]]
        return StripMesh(xy, np.vstack(self.uv), np.concatenate(self.w), tris, self.groups)


def _arc(center, r, a0, sweep, tol):
    n = max(2, int(math.ceil(abs(sweep) / (2 * math.acos(max(-1.0, 1 - tol / max(r, tol)))))) + 1)
    n = max(n, 3 if abs(sweep) > 1.0 else 2)
    ang = a0 + sweep * np.linspace(0.0, 1.0, n)
    return center + r * np.column_stack([np.cos(ang), np.sin(ang)])


_SHRINK = (0.75, 0.5, 0.35, 0.25, 0.15, 0.08, 0.03, 0.0)


def _folded(L, R) -> np.ndarray:
    """(n-1,) True where the quad between stations i and i+1 folds over."""
    l0, l1, r1, r0 = L[:-1], L[1:], R[1:], R[:-1]

    def cr(p, q, r):
        return (q[:, 0] - p[:, 0]) * (r[:, 1] - p[:, 1]) - (q[:, 1] - p[:, 1]) * (r[:, 0] - p[:, 0])
    eps = -1e-9 * max(1.0, float(np.abs(L).max()), float(np.abs(R).max())) ** 2
    m = np.minimum(np.minimum(cr(l0, l1, r1), cr(l0, r1, r0)), np.minimum(cr(l0, l1, r0), cr(l1, r1, r0)))
    return m < eps


def _unfold(Ls, Rs, C):
    """Pull station offsets toward the centre line where a quad still folds over (inner sides
    of piece ends on tight curves, abrupt width changes): the strip never turns inside out."""
    if len(Ls) < 2:
        return
    L, R = np.array(Ls), np.array(Rs)
    for _ in range(4 * len(L)):
        bad = np.flatnonzero(_folded(L, R))
        if len(bad) == 0:
            break
        j = int(bad[0])
        fixed = False
        for k in (j + 1, j):
            lk, rk, pk = L[k].copy(), R[k].copy(), C[k]
            for f in _SHRINK:
                for cl, cr_ in ((1.0, f), (f, 1.0), (f, f)):
                    L[k], R[k] = pk + cl * (lk - pk), pk + cr_ * (rk - pk)
                    if not _folded(L[j:j + 2], R[j:j + 2])[0]:
                        fixed = True
                        break
                if fixed:
                    break
            if fixed:
                break
            L[k], R[k] = lk, rk
        if not fixed:
            L[j], R[j], L[j + 1], R[j + 1] = C[j], C[j], C[j + 1], C[j + 1]
    Ls[:], Rs[:] = list(L), list(R)


def build_strip(xy, width, closed: bool = False, cap: str = "round", join: str = "round",
                aspect: float = 8.0, scale: float = 1.0, u0: float = 0.0,
                split_angle: float = SPLIT_ANGLE, tolerance: float = 0.25) -> StripMesh:
    """The strip mesh of a polyline ``xy`` (N, 2) px with full widths ``width`` (N,) px.

    ``aspect``: texture length / width (e.g. 256 / 32); ``scale`` stretches it along.
    ``join``: 'round' (pie slices at split vertices), 'miter' (mitre wedge up to MITER_LIMIT, else
    bevel) or 'bevel'.  ``tolerance``: chord error of arcs in px.
    """
    P, W = _clean(xy, width)
    B = _Builder()
    if len(P) == 0 or W.max() <= 0:
        return B.mesh()
    R = 0.5 * W
    if len(P) == 1 or (closed and len(P) < 3):
        if cap == "round" or closed:
            r = float(R.max())
            B.fan(P[0], (1.0, 0.0), (u0, 1.0 / (aspect * scale * max(2 * r, MIN_TEX_WIDTH))), r, 2 * r,
                  _arc(P[0], r, 0.0, 2 * math.pi, tolerance))
        return B.mesh()
    if closed:
        if np.hypot(*(P[-1] - P[0])) > 1e-6:
            P, R = np.vstack([P, P[:1]]), np.append(R, R[0])
        else:
            R[-1] = R[0]
    U = texcoord_u(P, 2 * R, aspect, scale, u0)
    D = np.diff(P, axis=0)
    seg_len = np.hypot(D[:, 0], D[:, 1])
    T = D / seg_len[:, None]
    NL = np.column_stack([T[:, 1], -T[:, 0]])  # screen-left normals (y down)
    nv = len(P)
    # turning angle at interior vertices (positive: clockwise on screen)
    theta = np.zeros(nv)
    if nv > 2:
        t0, t1 = T[:-1], T[1:]
        theta[1:-1] = np.arctan2(t0[:, 0] * t1[:, 1] - t0[:, 1] * t1[:, 0], (t0 * t1).sum(1))
    if closed:
        t0, t1 = T[-1], T[0]
        theta[0] = theta[-1] = math.atan2(t0[0] * t1[1] - t0[1] * t1[0], float(t0 @ t1))
    split = np.abs(theta) > split_angle
    split[0] = split[-1] = True
    du = 1.0 / (aspect * scale)

    # offsets at every vertex (for split vertices: computed per piece end below)
    def offsets(i, seg):
        """Left and right offset points of vertex i; ``seg`` is the segment for piece ends."""
        r = R[i]
        if seg is not None:
            n = NL[seg]
            return P[i] + r * n, P[i] - r * n
        n = NL[i - 1] + NL[i]
        n /= max(np.hypot(*n), _EPS)
        c = max(float(n @ NL[i]), 0.2)  # cos(theta / 2)
        half = abs(theta[i]) / 2
        out_len = r / c
        lim = 0.5 * min(seg_len[i - 1], seg_len[i]) / max(math.tan(half), _EPS)
        in_len = min(r, lim) / c  # inner side clamped: no fold-over
        if theta[i] > 0:  # clockwise: the right side is inside
            return P[i] + out_len * n, P[i] - in_len * n
        return P[i] + in_len * n, P[i] - out_len * n

    bv = np.flatnonzero(split)
    for a, b in zip(bv[:-1], bv[1:]):
        Ls, Rs = [], []
        for i in range(a, b + 1):
            seg = a if i == a else (b - 1 if i == b else None)
            lp, rp = offsets(i, seg)
            Ls.append(lp)
            Rs.append(rp)
        _unfold(Ls, Rs, P[a:b + 1])
        st = np.arange(a, b + 1)
        uu = U[st]
        Li = B.add(np.array(Ls), np.column_stack([uu, np.zeros(len(st))]), 2 * R[st])
        Ri = B.add(np.array(Rs), np.column_stack([uu, np.ones(len(st))]), 2 * R[st])
        B.quads(Li, Ri)

    def ucoef(i):
        return (U[i], du / max(2 * R[i], MIN_TEX_WIDTH))

    # joins at interior split vertices (and the closing vertex of a closed stroke)
    join_v = [i for i in bv if 0 < i < nv - 1] + ([0] if closed else [])
    for i in join_v:
        r = R[i]
        if r <= 0:
            continue
        tin, tout = (T[i - 1], T[i]) if i > 0 else (T[-1], T[0])
        nin, nout = np.array([tin[1], -tin[0]]), np.array([tout[1], -tout[0]])
        th = theta[i]
        tang = tin + tout
        if np.hypot(*tang) < 1e-6:
            tang = tin
        # the gap on the outer side: left when turning clockwise on screen (th > 0), else right
        s = 1.0 if th > 0 else -1.0
        if abs(th) < 1e-9:
            continue
        if join == "round":  # pie slice between the two flat piece ends
            a_in = math.atan2(s * nin[1], s * nin[0])
            rim = _arc(P[i], r, a_in, th, tolerance)
        else:
            rim = [P[i] + s * r * nin]
            half = abs(th) / 2
            if join == "miter" and 1.0 / max(math.cos(half), 1e-9) <= MITER_LIMIT:
                m = nin + nout
                m /= max(np.hypot(*m), _EPS)
                rim.append(P[i] + s * m * r / math.cos(half))
            rim = np.array(rim + [P[i] + s * r * nout])
        B.pie(P[i], U[i], ucoef(i)[1], 0.0 if s > 0 else 1.0, 2 * r, rim)

    # caps
    if not closed and cap != "butt":
        for i, seg, sgn in ((0, 0, -1.0), (nv - 1, nv - 2, 1.0)):
            r = R[i]
            if r <= 0:
                continue
            t = T[seg] * sgn
            n = NL[seg]
            if cap == "round":
                a0 = math.atan2(n[1], n[0])
                # from the left offset through the tip to the right offset (end) or back (start)
                sweep = math.pi if sgn > 0 else -math.pi
                rim = _arc(P[i], r, a0, sweep, tolerance)
            else:
                rim = np.array([P[i] + r * n, P[i] + r * n + r * t, P[i] - r * n + r * t, P[i] - r * n])
            B.fan(P[i], T[seg], ucoef(i), r, 2 * r, rim)
    return B.mesh()


def strip_of_mark(m, tex) -> StripMesh:
    """The strip of a :class:`nprcli.styling.Mark` with a texture of aspect ``tex.aspect``."""
    spec = m.texture
    join = getattr(m, "join", "round")
    return build_strip(m.xy, m.width, m.closed, m.cap, join, tex.aspect, float(spec.scale),
                       stroke_offset(m.xy))


# ------------------------------------------------------------ rasterizing ---

def _triangles(marks, s):
    """All strip triangles of the marks in the supersampled frame: (K, 3, 2) corners, (K, 3, 2)
    uv, (K,) mark index; plus per-mark texture / mip level tables."""
    from nprcli.marks.textures import get_texture

    texs, tex_ids = [], {}
    corners, uvs, owner = [], [], []
    mark_level, mark_tex = [], []
    for mi, m in enumerate(marks):
        tex = get_texture(m.texture)
        if id(tex) not in tex_ids:
            tex_ids[id(tex)] = len(texs)
            texs.append(tex)
        mark_tex.append(tex_ids[id(tex)])
        wmax = float(np.max(m.width)) if len(m.width) else 0.0
        mark_level.append(tex.level_for(wmax * s))
        mesh = strip_of_mark(m, tex)
        if len(mesh.tris):
            corners.append(mesh.xy[mesh.tris] * s)
            uvs.append(mesh.uv[mesh.tris])
            owner.append(np.full(len(mesh.tris), mi))
    if not corners:
        return None
    return (np.concatenate(corners), np.concatenate(uvs), np.concatenate(owner),
            texs, np.asarray(mark_tex), np.asarray(mark_level))


def render_textured(marks, width: int, height: int, s: int):
    """Dense form of :func:`textured_coverage`: (colour (H, W, 3) premultiplied 0..255,
    coverage (H, W) 0..1)."""
    colour = np.zeros((height, width, 3))
    cover = np.zeros((height, width))
    pix, cov, rgb = textured_coverage(marks, width, height, s)
    cover.reshape(-1)[pix] = cov
    colour.reshape(-1, 3)[pix] = rgb * 255.0
    return colour, cover


def textured_coverage(marks, width: int, height: int, s: int):
    """Rasterize textured marks (every ``m.texture`` a StrokeTexture) at ``s`` x ``s`` samples
    per pixel, touching only the samples under the strips.

    Scanline conversion in numpy, all triangles at once: for every (triangle, sample row) pair
    the span of sample centres with all barycentric coordinates >= 0 is solved exactly, the
    spans are expanded to samples, uv is interpolated (affine per triangle) and the texture
    sampled bilinearly from the mark's mip level.  Where triangles overlap (joins, crossing
    strokes) a sample keeps the most ink.  Returns the pixels with ink as (flat pixel indices
    ``row * width + col`` (K,) ascending, coverage (K,) in 0..1, premultiplied colour (K, 3) in
    0..1): the box filter of the samples.
    """
    from nprcli.marks.textures import sample

    none = (np.zeros(0, np.int64), np.zeros(0), np.zeros((0, 3)))
    got = _triangles(marks, s)
    if got is None:
        return none
    C, UV, owner, texs, mark_tex, mark_level = got
    Ws, Hs = width * s, height * s
    A = np.ones((len(C), 3, 3))
    A[:, :2, :] = np.transpose(C, (0, 2, 1))
    det = np.linalg.det(A)
    ylo = np.maximum(np.floor(C[:, :, 1].min(axis=1) - 0.5).astype(np.int64) + 1, 0)
    yhi = np.minimum(np.floor(C[:, :, 1].max(axis=1) - 0.5).astype(np.int64), Hs - 1)
    ok = (np.abs(det) > 1e-9) & (yhi >= ylo)
    C, UV, owner, A, ylo, yhi = C[ok], UV[ok], owner[ok], A[ok], ylo[ok], yhi[ok]
    if len(C) == 0:
        return none
    Binv = np.linalg.inv(A)  # barycentric: lam = Binv @ [x, y, 1]
    M = np.transpose(UV, (0, 2, 1)) @ Binv  # uv = M @ [x, y, 1]
    # (triangle, row) pairs and the exact span of each row
    nrow = yhi - ylo + 1
    tri = np.repeat(np.arange(len(C)), nrow)
    yc = (ylo[tri] + np.arange(int(nrow.sum())) - np.repeat(np.cumsum(nrow) - nrow, nrow)) + 0.5
    xmin = np.maximum(C[tri, :, 0].min(axis=1), 0.0)
    xmax = np.minimum(C[tri, :, 0].max(axis=1), float(Ws))
    for k in range(3):
        a = Binv[tri, k, 0]
        c = Binv[tri, k, 1] * yc + Binv[tri, k, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            x = -c / a
        pos, neg = a > 1e-12, a < -1e-12
        xmin = np.where(pos, np.maximum(xmin, x - 1e-6), xmin)
        xmax = np.where(neg, np.minimum(xmax, x + 1e-6), xmax)
        flat = ~pos & ~neg
        xmax = np.where(flat & (c < -1e-9), -1.0, xmax)
    i0 = np.ceil(xmin - 0.5).astype(np.int64)
    i1 = np.minimum(np.floor(xmax - 0.5).astype(np.int64), Ws - 1)
    span = np.maximum(i1 - i0 + 1, 0)
    keep = span > 0
    tri, yc, i0, span = tri[keep], yc[keep], i0[keep], span[keep]
    if len(tri) == 0:
        return none
    # uv at each span's first sample, and its step per sample
    x0 = i0 + 0.5
    u0 = M[tri, 0, 0] * x0 + M[tri, 0, 1] * yc + M[tri, 0, 2]
    v0 = M[tri, 1, 0] * x0 + M[tri, 1, 1] * yc + M[tri, 1, 2]
    pair = np.repeat(np.arange(len(tri)), span)
    dx = np.arange(int(span.sum())) - np.repeat(np.cumsum(span) - span, span)
    u = u0[pair] + dx * M[tri, 0, 0][pair]
    v = v0[pair] + dx * M[tri, 1, 0][pair]
    mk = owner[tri][pair]
    key = (yc.astype(np.int64) * Ws + i0)[pair] + dx
    ink = np.empty(len(key), np.float32)
    tk = mark_tex[mk] * 64 + mark_level[mk]
    for kk in np.unique(tk):
        sel = tk == kk
        ink[sel] = sample(texs[int(kk) // 64].levels[int(kk) % 64], u[sel], v[sel])
    alpha = np.array([float(m.alpha) for m in marks])
    strength = np.array([float(m.texture.strength) for m in marks])
    cov = (alpha[mk] * (1.0 - strength[mk] + strength[mk] * ink)).astype(np.float32)
    # one value per sample: the most ink (and that mark's colour): sort by (sample, -ink)
    q = np.round((1.0 - np.clip(cov, 0.0, 1.0)) * (1 << 20)).astype(np.int64)
    order = np.argsort((key << 21) | q)
    ks = key[order]
    first = order[np.r_[True, ks[1:] != ks[:-1]]]
    key, cov, mk = key[first], cov[first].astype(np.float64), mk[first]
    py, px = np.divmod(key, Ws)
    pix, inv = np.unique((py // s) * width + (px // s), return_inverse=True)
    norm = 1.0 / (s * s)
    cover = np.bincount(inv, cov, minlength=len(pix)) * norm
    rgb = np.array([m.color for m in marks], np.float64).reshape(-1, 3)
    if (rgb == rgb[0]).all():
        colour = cover[:, None] * rgb[0]
    else:
        col = rgb[mk]
        colour = np.column_stack([np.bincount(inv, cov * col[:, ch], minlength=len(pix)) * norm
                                  for ch in range(3)])
    return pix, np.clip(cover, 0.0, 1.0), colour


# ----------------------------------------------------------------- SVG -----

def profiled_polyline(m, tex) -> tuple[np.ndarray, np.ndarray]:
    """SVG stand-in for a textured mark: its polyline resampled along the arc (every 1/48 of a
    texture tile, at least 1 px; original vertices kept) with the width multiplied by the
    texture's profile (column-average coverage, max 1) at each point's texture coordinate u:
    ``w * (1 - strength + strength * profile(u))``. Same u as the PNG strip."""
    from nprcli.marks.textures import profile_at

    P, W = _clean(m.xy, m.width)
    if len(P) < 2:
        return P, W
    spec = m.texture
    U = texcoord_u(P, W, tex.aspect, float(spec.scale), stroke_offset(m.xy))
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(P, axis=0).T))])
    w_mid = max(float(np.median(W)), MIN_TEX_WIDTH)
    step = max(tex.aspect * float(spec.scale) * w_mid / 48.0, 1.0)
    n = int(s[-1] // step)
    ss = np.union1d(s, np.arange(1, n + 1) * step) if n > 0 else s
    ss = ss[ss <= s[-1]]
    xy = np.column_stack([np.interp(ss, s, P[:, 0]), np.interp(ss, s, P[:, 1])])
    w = np.interp(ss, s, W)
    u = np.interp(ss, s, U)
    k = float(spec.strength)
    return xy, w * (1.0 - k + k * profile_at(tex, u))
