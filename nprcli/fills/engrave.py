"""Ray-traced hatching after Leister ("Computer generated copper plates", 1994): engraving
lines are the sections of the visible surface with families of parallel planes.

For the primary-ray hit x of a pixel (the G-buffer's point) and plane family i with unit normal
e_i, offset e_i4 and period a_i: f_i = e_i·x + e_i4 and

    b_i = (f_i mod a_i) / a_i          for f_i > 0
    b_i = (a_i - |f_i| mod a_i) / a_i  otherwise,

a sawtooth in [0, 1) that is 0 on every plane of the family. The distance to the nearest
plane, d_i = 2 min(b_i, 1 - b_i) in [0, 1], is thresholded (the post-process): family i inks
where d_i < tau = strength · darkness (a line of width tau · a_i centred on each plane, at most
3 x ``thickness`` px on screen). Families combine by product (paper white left = the product of
(1 - ink_i)) or max (ink = the largest ink_i); both give crossing hatches. The darkness
weighting (1 - brightness) makes lines thin to nothing in lit areas and swell in shadow, as on a
copper plate. PNG: per pixel, the threshold anti-aliased over one pixel with the image-space
gradient.

SVG: the plane sections themselves, traced as polylines on the visible surface by marching
squares on sin(pi f_i / a_i) over the G-buffer points (zero on every plane; cells across depth or
object jumps are skipped), drawn as variable-width strokes whose width is the PNG line's width
there (tau times the on-screen plane spacing, capped); runs thinner than 0.25 px are dropped.
"""

from __future__ import annotations

import numpy as np

from nprcli.fills import brightness, image_gradient, pixel_mask, rgb
from nprcli.fills.geometry import FillOutput, UnderlayMark
from nprcli.fills.trace import chain, iso_segments
from nprcli.style.shading import Mark, simplify

MIN_WIDTH_PX = 0.25
MAX_WIDTH = 3.0     # x thickness: widest line on screen, px


def leister_b(f: np.ndarray, a: float) -> np.ndarray:
    """Leister's b_i: (f mod a)/a for f > 0, else (a - |f| mod a)/a; in [0, 1]."""
    pos = np.fmod(np.abs(f), a) / a
    return np.where(f > 0, pos, (a - np.fmod(np.abs(f), a)) / a) % 1.0


def families(fill, mesh):
    """[(unit normal (3,), offset, period)] in world units."""
    diag = mesh.diagonal
    out = []
    for ex, ey, ez, e4, a in fill.planes:
        e = np.array([ex, ey, ez], np.float64)
        out.append((e / np.linalg.norm(e), e4 * diag, a * diag))
    return out


def fields(fill, ctx):
    """(tau (H, W), [(f_i (H, W), a_i)], mask)."""
    gb = ctx.gbuffer
    mask = pixel_mask(fill, ctx)
    dark = np.clip(1.0 - brightness(fill, gb, ctx.camera), 0.0, 1.0) ** fill.gamma
    tau = np.where(mask, fill.strength * dark, 0.0)
    point = np.where(gb.mask[..., None], gb.point, 0.0)
    fams = [(point @ e + e4, a) for e, e4, a in families(fill, ctx.pipe.surface)]
    return tau, fams, mask


def ink(fill, ctx) -> np.ndarray:
    """(H, W) ink coverage in 0..1."""
    tau, fams, mask = fields(fill, ctx)
    inks = []
    for f, a in fams:
        b = leister_b(f, a)
        d = 2.0 * np.minimum(b, 1.0 - b)
        gy, gx = image_gradient(f / a)
        g = np.clip(2.0 * np.hypot(gx, gy), 1e-4, 0.5)            # d per px
        t = np.minimum(tau, fill.thickness * MAX_WIDTH * g)        # width cap on screen
        inks.append(np.where(mask & (t > 0), np.clip((t - d) / g + 0.5, 0.0, 1.0), 0.0))
    if fill.combine == "product":
        return 1.0 - np.prod([1.0 - k for k in inks], axis=0)
    return np.max(inks, axis=0)


def section_lines(fill, ctx) -> list[Mark]:
    """Plane sections on the visible surface as variable-width marks."""
    gb = ctx.gbuffer
    tau, fams, mask = fields(fill, ctx)
    color = tuple(float(c) for c in rgb(fill.color))
    h, w = mask.shape
    obj = gb.obj
    depth = np.where(gb.mask, gb.depth, 0.0)
    cell_ok = mask[:-1, :-1] & mask[:-1, 1:] & mask[1:, 1:] & mask[1:, :-1]
    cell_ok &= (obj[:-1, :-1] == obj[1:, 1:]) & (obj[:-1, 1:] == obj[1:, :-1]) & (obj[:-1, :-1] == obj[:-1, 1:])
    dc = np.stack([depth[:-1, :-1], depth[:-1, 1:], depth[1:, 1:], depth[1:, :-1]])
    px = ctx.camera.pixel_scale
    if ctx.camera.ortho:
        tol = 3.0 / px
    else:
        tol = 3.0 * np.maximum(depth[:-1, :-1], 1e-12) / px
    marks = []
    for f, a in fams:
        u = f / a
        uc = np.stack([u[:-1, :-1], u[:-1, 1:], u[1:, 1:], u[1:, :-1]])
        ok = cell_ok & (np.ptp(uc, axis=0) < 0.45) & (np.ptp(dc, axis=0) < tol + 4 * np.ptp(uc, axis=0) * a)
        gy, gx = image_gradient(u)
        g = np.hypot(gx, gy)                               # planes per px
        spacing_px = 1.0 / np.maximum(g, 1e-9)
        width = np.where(mask, np.minimum(tau * spacing_px, fill.thickness * MAX_WIDTH), 0.0)
        for pts, _closed in chain(*iso_segments(np.sin(np.pi * u), ok)):
            if len(pts) < 2:
                continue
            ix = np.clip(pts[:, 0].astype(np.int64), 0, w - 1)
            iy = np.clip(pts[:, 1].astype(np.int64), 0, h - 1)
            wd = width[iy, ix]
            on = wd >= MIN_WIDTH_PX
            edges = np.diff(np.concatenate([[0], on.astype(np.int8), [0]]))
            for s, e in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)):
                if e - s < 2:
                    continue
                seg, sw = pts[s:e], wd[s:e]
                keep = simplify(seg, 0.2)
                marks.append(Mark(seg[keep], sw[keep], color, 1.0, False, "round", "engrave", 0))
    return marks


def render(fill, ctx) -> FillOutput:
    cov = ink(fill, ctx)
    h, w = cov.shape
    raster = np.zeros((h, w, 4))
    raster[..., :3] = rgb(fill.color)
    raster[..., 3] = cov
    marks = section_lines(fill, ctx)
    ctx.pipe.stats.count("engrave_lines", len(marks))
    underlay = [UnderlayMark(f"fill{ctx.index}e{k}", m, ctx.plotter) for k, m in enumerate(marks)]
    return FillOutput(raster=raster, underlay=underlay)
