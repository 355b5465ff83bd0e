"""A small log-log scatter plot drawn with Pillow (no plotting library needed)."""

from __future__ import annotations

import math

import numpy as np
from PIL import Image, ImageDraw

PALETTE = [(31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
           (140, 86, 75), (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207)]


def _decades(lo: float, hi: float) -> list[float]:
    """Tick values: powers of ten, with 2 and 5 between them when the range is short, and more
    when it is under a decade (so every panel has ticks)."""
    ks = range(math.floor(math.log10(lo)), math.ceil(math.log10(hi)) + 1)
    span = math.log10(hi / lo)
    steps = (1, 1.5, 2, 3, 5, 7) if span < 1 else (1, 2, 5) if span < 2.5 else (1,)
    return [m * 10.0 ** k for k in ks for m in steps]


def panel(draw: ImageDraw.ImageDraw, box, series: dict, title: str, xlabel: str, ylabel: str):
    """series: label -> (x (N,), y (N,)) positive values, drawn as connected markers."""
    x0, y0, x1, y1 = box
    left, right, top, bottom = x0 + 62, x1 - 10, y0 + 38, y1 - 40  # title, then the y unit, above
    xs = np.concatenate([np.asarray(v[0], float) for v in series.values()])
    ys = np.concatenate([np.asarray(v[1], float) for v in series.values()])
    xs, ys = xs[xs > 0], ys[ys > 0]
    if len(xs) == 0 or len(ys) == 0:
        return
    lx = (math.log10(xs.min()) - 0.1, math.log10(xs.max()) + 0.1)
    ly = (math.log10(ys.min()) - 0.2, math.log10(ys.max()) + 0.2)

    def tx(v):
        return left + (math.log10(v) - lx[0]) / (lx[1] - lx[0]) * (right - left)

    def ty(v):
        return bottom - (math.log10(v) - ly[0]) / (ly[1] - ly[0]) * (bottom - top)

    draw.rectangle([left, top, right, bottom], outline=(0, 0, 0))
    for d in _decades(10 ** lx[0], 10 ** lx[1]):
        if 10 ** lx[0] <= d <= 10 ** lx[1]:
            draw.line([tx(d), top, tx(d), bottom], fill=(225, 225, 225))
            draw.text((tx(d) - 12, bottom + 4), f"{d:g}", fill=(0, 0, 0))
    for d in _decades(10 ** ly[0], 10 ** ly[1]):
        if 10 ** ly[0] <= d <= 10 ** ly[1]:
            draw.line([left, ty(d), right, ty(d)], fill=(225, 225, 225))
            draw.text((x0 + 4, ty(d) - 6), f"{d:g}", fill=(0, 0, 0))
    draw.text((left, y0 + 4), title, fill=(0, 0, 0))
    draw.text(((left + right) // 2 - 40, bottom + 20), xlabel, fill=(0, 0, 0))
    draw.text((x0 + 4, y0 + 20), ylabel, fill=(0, 0, 0))
    for k, (label, (x, y)) in enumerate(series.items()):
        c = PALETTE[k % len(PALETTE)]
        pts = [(tx(a), ty(b)) for a, b in zip(x, y) if a > 0 and b > 0]
        if len(pts) > 1:
            draw.line(pts, fill=c, width=2)
        for px, py in pts:
            draw.ellipse([px - 3, py - 3, px + 3, py + 3], fill=c)
        draw.text((right - 150, top + 4 + 12 * k), label, fill=c)


def grid_plot(panels: list[tuple[str, str, str, dict]], cols: int = 2, cell=(560, 380)) -> Image.Image:
    """panels: (title, xlabel, ylabel, series) each; returns the image."""
    rows = (len(panels) + cols - 1) // cols
    img = Image.new("RGB", (cols * cell[0], rows * cell[1]), (255, 255, 255))
    draw = ImageDraw.Draw(img)
    for k, (title, xl, yl, series) in enumerate(panels):
        r, c = divmod(k, cols)
        panel(draw, (c * cell[0], r * cell[1], (c + 1) * cell[0], (r + 1) * cell[1]), series, title, xl, yl)
    return img
