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

:func:`render_textured` rasterizes many strips at once: every quad or fan is filled into an
integer *index buffer* (Pillow, in the supersampled frame) with its own id, then, for every
covered sample, the texture coordinates come from the affine (barycentric) map of the triangle
of that quad containing the sample, and the texture is sampled bilinearly from the mip level
matching the stroke width (numpy, vectorized over all samples).  Where strips overlap the
last one drawn wins.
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

def _affine(xy, uv, tri):
    """(K, 2, 3) maps [u, v] = M @ [x, y, 1] of triangles ``tri`` (K, 3); degenerate ones give
    the first vertex's uv everywhere."""
    A = np.ones((len(tri), 3, 3))
    A[:, :2, :] = np.transpose(xy[tri], (0, 2, 1))  # columns = vertices
    Uv = np.transpose(uv[tri], (0, 2, 1))  # (K, 2, 3)
    det = np.linalg.det(A)
    ok = np.abs(det) > 1e-9
    M = np.zeros((len(tri), 2, 3))
    if ok.any():
        M[ok] = Uv[ok] @ np.linalg.inv(A[ok])
    M[~ok, :, 2] = uv[tri[~ok, 0]]
    return M


def render_textured(marks, width: int, height: int, s: int):
    """Rasterize textured marks (every ``m.texture`` a StrokeTexture) at ``s`` x supersampling.

    Returns (colour (H, W, 3) premultiplied 0..255 float64, coverage (H, W) 0..1): the same
    quantities as the box-reduced colour / cover images of the plain PNG path.
    """
    _T0=__import__("time").perf_counter()
    from PIL import Image, ImageDraw

    from .stroke_textures import get_texture, sample

    texs, tex_ids = [], {}
    print('L10', round(__import__('time').perf_counter()-_T0,3))
    outlines, maps_a, maps_b, diag, prim_mark = [], [], [], [], []
    print('L11', round(__import__('time').perf_counter()-_T0,3))
    mark_level, mark_tex, mark_rgb, mark_alpha, mark_strength = [], [], [], [], []
    print('L12', round(__import__('time').perf_counter()-_T0,3))
    for mi, m in enumerate(marks):
        tex = get_texture(m.texture)
        key = id(tex)
        if key not in tex_ids:
            tex_ids[key] = len(texs)
            texs.append(tex)
        mesh = strip_of_mark(m, tex)
        mark_tex.append(tex_ids[key])
        wmax = float(np.max(m.width)) if len(m.width) else 0.0
        mark_level.append(tex.level_for(wmax * s))
        mark_rgb.append(m.color)
        mark_alpha.append(float(m.alpha))
        mark_strength.append(float(m.texture.strength))
        if not mesh.groups:
            continue
        xy = mesh.xy * s
        tri_a, tri_b, dg = [], [], []
        for kind, idx in mesh.groups:
            outlines.append(xy[idx])
            if kind == "quad":
                tri_a.append(idx[[0, 1, 2]])
                tri_b.append(idx[[0, 2, 3]])
                dg.append(idx[[0, 2, 1]])
            elif kind == "tri":
                tri_a.append(idx)
                tri_b.append(idx)
                dg.append(idx[[0, 0, 0]])
            else:  # uv is affine on a fan: the map of its largest triangle
                q = mesh.xy[idx]
                e1, e2 = q[1:-1] - q[0], q[2:] - q[0]
                j = 1 + int(np.argmax(np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])))
                t = idx[[0, j, j + 1]]
                tri_a.append(t)
                tri_b.append(t)
                dg.append(idx[[0, 0, 0]])
            prim_mark.append(mi)
        maps_a.append(_affine(xy, mesh.uv, np.array(tri_a)))
        maps_b.append(_affine(xy, mesh.uv, np.array(tri_b)))
        diag.append(xy[np.array(dg)])  # (K, 3, 2): diagonal start, end, a vertex on side a
    colour = np.zeros((height, width, 3))
    print('L52', round(__import__('time').perf_counter()-_T0,3))
    cover = np.zeros((height, width))
    print('L53', round(__import__('time').perf_counter()-_T0,3))
    if not outlines:
        return colour, cover
    maps_a, maps_b, diag = np.concatenate(maps_a), np.concatenate(maps_b), np.concatenate(diag)
    print('L56', round(__import__('time').perf_counter()-_T0,3))
    prim_mark = np.asarray(prim_mark)
    print('L57', round(__import__('time').perf_counter()-_T0,3))
    # index buffer over the bounding box of everything (supersampled frame)
    allp = np.vstack(outlines)
    print('L59', round(__import__('time').perf_counter()-_T0,3))
    x0 = max(int(math.floor(allp[:, 0].min())) - 1, 0)
    print('L60', round(__import__('time').perf_counter()-_T0,3))
    y0 = max(int(math.floor(allp[:, 1].min())) - 1, 0)
    print('L61', round(__import__('time').perf_counter()-_T0,3))
    x1 = min(int(math.ceil(allp[:, 0].max())) + 2, width * s)
    print('L62', round(__import__('time').perf_counter()-_T0,3))
    y1 = min(int(math.ceil(allp[:, 1].max())) + 2, height * s)
    print('L63', round(__import__('time').perf_counter()-_T0,3))
    if x1 <= x0 or y1 <= y0:
        return colour, cover
    img = Image.new("I", (x1 - x0, y1 - y0), 0)
    print('L66', round(__import__('time').perf_counter()-_T0,3))
    draw = ImageDraw.Draw(img)
    print('L67', round(__import__('time').perf_counter()-_T0,3))
    off = np.array([x0, y0], np.float64)
    print('L68', round(__import__('time').perf_counter()-_T0,3))
    for k, poly in enumerate(outlines):
        draw.polygon((poly - off).ravel().tolist(), fill=k + 1)
    buf = np.asarray(img)
    print('L71', round(__import__('time').perf_counter()-_T0,3))
    flat = np.flatnonzero(buf)
    print('L72', round(__import__('time').perf_counter()-_T0,3))
    if len(flat) == 0:
        return colour, cover
    prim = buf.ravel()[flat].astype(np.int64) - 1
    print('L75', round(__import__('time').perf_counter()-_T0,3))
    bw = x1 - x0
    print('L76', round(__import__('time').perf_counter()-_T0,3))
    py, px = np.divmod(flat, bw)
    print('L77', round(__import__('time').perf_counter()-_T0,3))
    px = px + x0
    print('L78', round(__import__('time').perf_counter()-_T0,3))
    py = py + y0
    print('L79', round(__import__('time').perf_counter()-_T0,3))
    fx, fy = px.astype(np.float64), py.astype(np.float64)
    print('L80', round(__import__('time').perf_counter()-_T0,3))
    # which triangle of the quad: the side of the diagonal (d0 -> d1) the sample is on
    d0, d1, dv = diag[prim, 0], diag[prim, 1], diag[prim, 2]
    print('L82', round(__import__('time').perf_counter()-_T0,3))
    ex, ey = d1[:, 0] - d0[:, 0], d1[:, 1] - d0[:, 1]
    print('L83', round(__import__('time').perf_counter()-_T0,3))
    side_p = ex * (fy - d0[:, 1]) - ey * (fx - d0[:, 0])
    print('L84', round(__import__('time').perf_counter()-_T0,3))
    side_a = ex * (dv[:, 1] - d0[:, 1]) - ey * (dv[:, 0] - d0[:, 0])
    print('L85', round(__import__('time').perf_counter()-_T0,3))
    use_a = side_p * side_a >= 0
    print('L86', round(__import__('time').perf_counter()-_T0,3))
    M = np.where(use_a[:, None, None], maps_a[prim], maps_b[prim])
    print('L87', round(__import__('time').perf_counter()-_T0,3))
    u = M[:, 0, 0] * fx + M[:, 0, 1] * fy + M[:, 0, 2]
    print('L88', round(__import__('time').perf_counter()-_T0,3))
    v = M[:, 1, 0] * fx + M[:, 1, 1] * fy + M[:, 1, 2]
    print('L89', round(__import__('time').perf_counter()-_T0,3))
    mk = prim_mark[prim]
    print('L90', round(__import__('time').perf_counter()-_T0,3))
    level = np.asarray(mark_level)[mk]
    print('L91', round(__import__('time').perf_counter()-_T0,3))
    tid = np.asarray(mark_tex)[mk]
    print('L92', round(__import__('time').perf_counter()-_T0,3))
    ink = np.empty(len(flat), np.float32)
    print('L93', round(__import__('time').perf_counter()-_T0,3))
    key = tid * 64 + level
    print('L94', round(__import__('time').perf_counter()-_T0,3))
    for kk in np.unique(key):
        sel = key == kk
        tex = texs[int(kk) // 64]
        ink[sel] = sample(tex.levels[int(kk) % 64], u[sel], v[sel])
    strength = np.asarray(mark_strength)[mk]
    print('L99', round(__import__('time').perf_counter()-_T0,3))
    cov = np.asarray(mark_alpha)[mk] * (1.0 - strength + strength * ink)
    print('L100', round(__import__('time').perf_counter()-_T0,3))
    fidx = (py // s) * width + (px // s)
    print('L101', round(__import__('time').perf_counter()-_T0,3))
    n = width * height
    print('L102', round(__import__('time').perf_counter()-_T0,3))
    norm = 1.0 / (s * s)
    print('L103', round(__import__('time').perf_counter()-_T0,3))
    cover = (np.bincount(fidx, cov, minlength=n) * norm).reshape(height, width)
    print('L104', round(__import__('time').perf_counter()-_T0,3))
    rgb = np.asarray(mark_rgb, np.float64)[mk]
    print('L105', round(__import__('time').perf_counter()-_T0,3))
    for c in range(3):
        colour[..., c] = (np.bincount(fidx, cov * rgb[:, c], minlength=n) * norm * 255.0).reshape(height, width)
    return colour, np.clip(cover, 0.0, 1.0)


# ----------------------------------------------------------------- SVG -----

def profiled_polyline(m, tex) -> tuple[np.ndarray, np.ndarray]:
    """SVG stand-in for a textured mark: its polyline resampled along the arc (every 1/48 of a
    texture tile, at least 1 px; original vertices kept) with the width multiplied by the
    texture's profile (column-average coverage, max 1) at each point's texture coordinate u:
    ``w * (1 - strength + strength * profile(u))``. Same u as the PNG strip."""
    print('L117', round(__import__('time').perf_counter()-_T0,3))
    from .stroke_textures import profile_at
    print('L118', round(__import__('time').perf_counter()-_T0,3))

    P, W = _clean(m.xy, m.width)
    print('L120', round(__import__('time').perf_counter()-_T0,3))
    if len(P) < 2:
        return P, W
    spec = m.texture
    print('L123', round(__import__('time').perf_counter()-_T0,3))
    U = texcoord_u(P, W, tex.aspect, float(spec.scale), stroke_offset(m.xy))
    print('L124', round(__import__('time').perf_counter()-_T0,3))
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(P, axis=0).T))])
    print('L125', round(__import__('time').perf_counter()-_T0,3))
    w_mid = max(float(np.median(W)), MIN_TEX_WIDTH)
    print('L126', round(__import__('time').perf_counter()-_T0,3))
    step = max(tex.aspect * float(spec.scale) * w_mid / 48.0, 1.0)
    print('L127', round(__import__('time').perf_counter()-_T0,3))
    n = int(s[-1] // step)
    print('L128', round(__import__('time').perf_counter()-_T0,3))
    ss = np.union1d(s, np.arange(1, n + 1) * step) if n > 0 else s
    print('L129', round(__import__('time').perf_counter()-_T0,3))
    ss = ss[ss <= s[-1]]
    print('L130', round(__import__('time').perf_counter()-_T0,3))
    xy = np.column_stack([np.interp(ss, s, P[:, 0]), np.interp(ss, s, P[:, 1])])
    print('L131', round(__import__('time').perf_counter()-_T0,3))
    w = np.interp(ss, s, W)
    print('L132', round(__import__('time').perf_counter()-_T0,3))
    u = np.interp(ss, s, U)
    print('L133', round(__import__('time').perf_counter()-_T0,3))
    k = float(spec.strength)
    print('L134', round(__import__('time').perf_counter()-_T0,3))
    return xy, w * (1.0 - k + k * profile_at(tex, u))
