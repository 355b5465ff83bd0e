"""Toon shading (Lake et al., "Stylized rendering techniques for scalable real-time 3D
animation", NPAR 2000).

The colour is C = a_g a_m + a_l a_m + d_l d_m max(L·n, 0); toon shading replaces the last
factor by a lookup: max(L·n, 0) indexes a 1D texture (or gradient of colour stops) whose texels
hold the precomputed colours, so the shade falls into a few flat bands. Without a texture the
lecture's 2-texel texture is used: shadow (a_g + a_l) a_m and lit (a_g + a_l) a_m + d_l d_m, with
the boundary at L·n = 0.5.

PNG: per pixel from the G-buffer (alpha = coverage); band edges are anti-aliased over one pixel
using the image-space gradient of L·n. SVG: flat-colour regions traced from the same buffer by
marching squares on the continuous field L·n - t (t = each band threshold), intersected with the
coverage, so the SVG boundary and the PNG edge are the same iso-line. Bands are stacked (band
k's region is L·n >= t_k) and drawn bottom to top; a linear gradient is drawn as ``bands``
flat steps.
"""

from __future__ import annotations

import numpy as np

from nprcli.fills import coverage, image_gradient, n_dot_l, rgb
from nprcli.fills.geometry import FillOutput, Region
from nprcli.fills.trace import region_loops
from nprcli.style.shading import simplify

SIMPLIFY_PX = 0.2


def stops(fill) -> tuple[np.ndarray, np.ndarray]:
    """(positions (K,), colours (K, 3)) of the fill's 1D texture."""
    if fill.gradient is not None:
        pos = np.array([p for p, _ in fill.gradient], np.float64)
        col = np.array([rgb(c) for _, c in fill.gradient])
        return pos, col
    if fill.texture is not None:
        n = len(fill.texture)
        return (np.arange(n) + 0.5) / n, np.array([rgb(c) for c in fill.texture])
    m = rgb(fill.material)
    shadow = np.clip(fill.ambient * m, 0, 1)
    lit = np.clip((fill.ambient + fill.diffuse) * m, 0, 1)
    return np.array([0.25, 0.75]), np.array([shadow, lit])


def bands(fill) -> tuple[np.ndarray, np.ndarray]:
    """Flat bands: (thresholds (B-1,), colours (B, 3)); band k covers t_{k-1} <= L·n < t_k."""
    pos, col = stops(fill)
    if fill.lookup == "linear" and len(pos) > 1:
        lo, hi = pos[0], pos[-1]
        edges = np.linspace(lo, hi, fill.bands + 1)
        centres = 0.5 * (edges[:-1] + edges[1:])
        cols = np.stack([np.interp(centres, pos, col[:, k]) for k in range(3)], axis=1)
        return edges[1:-1], cols
    thr = 0.5 * (pos[:-1] + pos[1:])
    keep = np.concatenate([[True], np.any(np.abs(col[1:] - col[:-1]) > 1e-9, axis=1)])
    return thr[keep[1:]], col[keep]


def shade(fill, ndl: np.ndarray) -> np.ndarray:
    """(H, W, 3) colour from the texture lookup at max(L·n, 0)."""
    f = np.clip(ndl, 0.0, 1.0)
    pos, col = stops(fill)
    if fill.lookup == "linear":
        return np.stack([np.interp(f, pos, col[:, k]) for k in range(3)], axis=-1)
    thr, cols = bands(fill)
    gy, gx = image_gradient(f)
    g = np.clip(np.hypot(gx, gy), 1e-6, 0.25)   # L·n change per pixel (capped at discontinuities)
    out = np.broadcast_to(cols[0], f.shape + (3,)).copy()
    for k, t in enumerate(thr):
        w = np.clip((f - t) / g + 0.5, 0.0, 1.0)[..., None]
        out += w * (cols[k + 1] - cols[k])
    return out


def regions(fill, ndl: np.ndarray, cov: np.ndarray, ident: str) -> list[Region]:
    """One flat-colour region per band (stacked regions L·n >= t_k within the coverage)."""
    f = np.clip(ndl, 0.0, 1.0)
    inside = cov - 0.5
    thr, cols = bands(fill)
    fields = [inside] + [np.minimum(f - t, inside) for t in thr]
    out = []
    for k, (field, c) in enumerate(zip(fields, cols)):
        polys = []
        for pts, _closed in region_loops(field):
            p = pts[simplify(pts, SIMPLIFY_PX)]
            if len(p) >= 4:
                area = 0.5 * abs(np.sum(p[:-1, 0] * p[1:, 1] - p[1:, 0] * p[:-1, 1]))
                if area >= 0.25:
                    polys.append(p[:-1])
        if polys:
            out.append(Region(f"{ident}b{k}", polys, tuple(float(v) for v in c)))
    return out


def render(fill, ctx) -> FillOutput:
    gb = ctx.gbuffer
    ndl = n_dot_l(gb, ctx.camera, fill.light)
    cov = coverage(fill, ctx)
    raster = np.concatenate([shade(fill, ndl), cov[..., None]], axis=-1)
    raster[cov <= 0, :3] = 0.0
    return FillOutput(raster=raster, underlay=regions(fill, ndl, cov, f"fill{ctx.index}"))
