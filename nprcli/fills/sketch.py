"""Pencil sketch after Lake et al. (NPAR 2000): a table of 2D stroke textures of increasing
density, picked per pixel by the brightness max(L·n, 0), over a paper texture.

The table is built by repeatedly placing random pencil strokes (seeded): texture k holds every
stroke of texture k - 1 plus new ones until its mean darkness reaches k / (levels - 1) of the
darkest; the upper half adds strokes across the first direction (cross-hatching). Strokes wrap
around the tile so it repeats seamlessly. Darker pixels pick denser textures (blended between
the two nearest levels). PNG only (the SVG gets nothing from this fill).

The textures are projected in screen space: they stay put on the screen while the model moves
under them, the "shower door" artefact the lecture warns about in animation.
"""

from __future__ import annotations

import numpy as np
from PIL import Image, ImageDraw

from nprcli.fills import coverage, darkness, pixel_mask, rgb
from nprcli.fills.geometry import FillOutput

MAX_DARK = 0.85
SS = 2   # stroke textures are drawn at 2x and reduced (anti-aliasing)


def texture_table(fill, rng: np.random.Generator) -> np.ndarray:
    """(levels, T, T) darkness of each stroke texture, 0 (paper) .. 1 (graphite)."""
    T = fill.tile
    S = T * SS
    trans = np.ones((S, S))                        # light let through by the graphite so far
    table = [np.zeros((T, T))]
    base = rng.uniform(0, np.pi)
    for k in range(1, fill.levels):
        target = MAX_DARK * k / (fill.levels - 1)
        for _ in range(400):
            layer = Image.new("L", (S, S), 0)
            draw = ImageDraw.Draw(layer)
            cross = k > fill.levels // 2 and rng.uniform() < 0.5
            for _ in range(6):
                ang = base + (np.pi / 2 if cross else 0.0) + rng.normal(0, 0.12)
                length = rng.uniform(0.25, 0.6) * S
                cx, cy = rng.uniform(0, S, 2)
                dx, dy = 0.5 * length * np.cos(ang), 0.5 * length * np.sin(ang)
                val = int(rng.uniform(70, 150))
                wd = max(1, int(round(rng.uniform(0.8, 1.6) * SS)))
                for ox in (-S, 0, S):
                    for oy in (-S, 0, S):
                        draw.line([(cx - dx + ox, cy - dy + oy), (cx + dx + ox, cy + dy + oy)], fill=val, width=wd)
            trans *= 1.0 - np.asarray(layer, np.float64) / 255.0
            dark = 1.0 - trans.reshape(T, SS, T, SS).mean(axis=(1, 3))
            if dark.mean() >= target:
                break
        table.append(dark)
    return np.stack(table)


def level_map(fill, ctx) -> np.ndarray:
    """(H, W) continuous texture index (0 = sparsest) per pixel."""
    return darkness(fill, ctx.gbuffer, ctx.camera) * (fill.levels - 1)


def paper(h: int, w: int, rng) -> np.ndarray:
    """(H, W, 3) paper: warm off-white with a soft grain."""
    coarse = rng.uniform(-1, 1, (h // 4 + 2, w // 4 + 2))
    grain = np.asarray(Image.fromarray(((coarse + 1) * 127.5).astype(np.uint8)).resize((w, h), Image.BILINEAR),
                       np.float64) / 127.5 - 1.0
    fine = rng.uniform(-1, 1, (h, w))
    g = 1.0 - 0.025 * (grain + 1) - 0.012 * (fine + 1)
    return g[..., None] * np.array([0.985, 0.97, 0.94])


def render(fill, ctx) -> FillOutput:
    gb = ctx.gbuffer
    h, w = gb.depth.shape
    rng = ctx.rng(fill)
    table = texture_table(fill, rng)
    q = level_map(fill, ctx)
    lo = np.clip(np.floor(q).astype(np.int64), 0, fill.levels - 1)
    hi = np.minimum(lo + 1, fill.levels - 1)
    t = q - lo
    T = fill.tile
    yy, xx = np.mgrid[0:h, 0:w]
    ty, tx = yy % T, xx % T
    ink = (1 - t) * table[lo, ty, tx] + t * table[hi, ty, tx]
    ink = np.where(pixel_mask(fill, ctx), ink, 0.0) * coverage(fill, ctx)
    graphite = rgb(fill.color)
    raster = np.zeros((h, w, 4))
    if fill.paper:
        pap = paper(h, w, rng)
        raster[..., :3] = pap * (1 - ink[..., None]) + graphite * ink[..., None]
        raster[..., 3] = 1.0
    else:
        raster[..., :3] = graphite
        raster[..., 3] = ink
    ctx.pipe.stats.count("sketch_textures", fill.levels)
    return FillOutput(raster=raster)
