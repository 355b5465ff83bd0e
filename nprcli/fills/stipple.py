"""Stippling: the model shaded as a white matte surface in greys, quantized to black and white
by random dithering.

The image is cut into cells of ``spacing`` px; each cell gets one candidate dot at a random
position inside it (a jittered grid: dots never clump), and the dot is inked when a uniform
random number is below the darkness (1 - brightness, through the tone curve) at that position.
So the expected dot density is proportional to the darkness: denser where darker. The random
stream is a seeded numpy Generator (the style's seed), so a seed gives identical output.

Dots are vector marks (a very short round-capped stroke each, which a plotter draws as a
dot), in a layer of their own below the lines, in both the PNG and the SVG; rows are visited
in alternating (serpentine) order so a plotter's pen travels little.
"""

from __future__ import annotations

import numpy as np

from nprcli.fills import darkness, pixel_mask, rgb
from nprcli.fills.geometry import FillOutput
from nprcli.style.shading import Layer, Mark


def dots(fill, ctx) -> np.ndarray:
    """(N, 2) dot centres in px, in plotting order."""
    gb = ctx.gbuffer
    h, w = gb.depth.shape
    dark = darkness(fill, gb, ctx.camera)
    mask = pixel_mask(fill, ctx)
    s = fill.spacing
    ny, nx = int(np.ceil(h / s)), int(np.ceil(w / s))
    rng = ctx.rng(fill)
    jitter = rng.uniform(0.0, 1.0, (ny, nx, 2))
    coin = rng.uniform(0.0, 1.0, (ny, nx))
    cy, cx = np.mgrid[0:ny, 0:nx]
    x = (cx + jitter[..., 0]) * s
    y = (cy + jitter[..., 1]) * s
    px = np.clip(x.astype(np.int64), 0, w - 1)
    py = np.clip(y.astype(np.int64), 0, h - 1)
    ink = mask[py, px] & (coin < dark[py, px]) & (x < w) & (y < h)
    x[1::2] = x[1::2, ::-1]          # serpentine rows
    y[1::2] = y[1::2, ::-1]
    ink[1::2] = ink[1::2, ::-1]
    return np.stack([x[ink], y[ink]], axis=1)


def render(fill, ctx) -> FillOutput:
    pts = dots(fill, ctx)
    color = tuple(float(c) for c in rgb(fill.color))
    e = 0.05 * fill.thickness
    width = np.full(2, fill.thickness)
    marks = [Mark(np.array([[x - e, y], [x + e, y]]), width, color, 1.0, False, "round", "stipple", 0)
             for x, y in pts.tolist()]
    ctx.pipe.stats.count("stipple_dots", len(marks))
    return FillOutput(layers=[Layer(0, "stipple", marks, plotter=ctx.plotter)])
