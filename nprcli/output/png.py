"""PNG output: the SVG's geometry, filled at 4x and box-filtered down (anti-aliasing)."""

from __future__ import annotations

import numpy as np
from PIL import Image, ImageDraw

from nprcli.marks.outline import stroke_polygons
from nprcli.style.schema import color_rgb
from nprcli.style.shading import Layer

SUPERSAMPLE = 4


def _as_capsule(mark, width_override):
    """((x0, y0), (x1, y1), radius) for a round-capped two-point mark of one width, which is
    exactly a capsule; else None."""
    if mark.cap != "round" or len(mark.xy) != 2:
        return None
    w = np.asarray(mark.width if width_override is None else [width_override] * 2, np.float64)
    if w[0] <= 0 or abs(w[0] - w[-1]) > 1e-9 * w[0]:
        return None
    r = max(0.5 * (float(w[0]) - 0.75 / SUPERSAMPLE), 0.0)  # thinned like the outlines below
    (x0, y0), (x1, y1) = mark.xy.tolist()
    return (x0, y0), (x1, y1), r


def _polys(mark, width_override):
    w = mark.width if width_override is None else np.full(len(mark.xy), width_override)
    # Pillow also fills the samples the outline touches, about half a sample beyond each side.
    # Thinning by 3/4 of a sample leaves isolated lines ~0.06 px heavier than exact and matches
    # SVG viewers (cairo, browsers), which composite each element's anti-aliased edge separately
    # and so darken dense drawings where strokes touch: within 1-2% of cairo's ink on our styles.
    w = np.maximum(np.asarray(w, np.float64) - 0.75 / SUPERSAMPLE, 0.0)
    return stroke_polygons(mark.xy, w, closed=mark.closed, cap=mark.cap, tolerance=0.02)


def render_png(drawing) -> Image.Image:
    """RGBA image of a :class:`~nprcli.drawing.Drawing` (opaque when there is a background):
    the fills' raster composited over the background, then every layer of marks."""
    return rasterize(drawing.layers, drawing.width, drawing.height, drawing.background, drawing.pen_px,
                     drawing.fills.raster)


def rasterize(layers: list[Layer], width: int, height: int, background: str | None,
              plotter_pen_px: float | None = None, underlay: np.ndarray | None = None) -> Image.Image:
    """RGBA image of layers of marks. ``underlay``: (H, W, 4) float RGBA in 0..1, straight
    alpha (fills), composited over the background below the lines."""
    s = SUPERSAMPLE
    if background:
        bg = np.array(color_rgb(background)) * 255.0
        base = np.empty((height, width, 4), np.float64)
        base[..., :3], base[..., 3] = bg, 255.0
    else:
        base = np.zeros((height, width, 4), np.float64)
    if underlay is not None:
        a = underlay[..., 3:4]
        base[..., :3] = base[..., :3] * (1 - a) + underlay[..., :3] * 255.0 * a
        base[..., 3] = base[..., 3] * (1 - a[..., 0]) + 255.0 * a[..., 0]
    for layer in layers:
        textured = [] if layer.plotter else [m for m in layer.marks if getattr(m, "texture", None) is not None]
        if textured:  # strip meshes with the texture sampled per supersample (nprcli.strips)
            from nprcli.marks.strips import render_textured
            c, a = render_textured(textured, width, height, s)
            base[..., :3] = base[..., :3] * (1 - a[..., None]) + c
            base[..., 3] = base[..., 3] * (1 - a) + 255.0 * a
            if len(textured) == len(layer.marks):
                continue
        colour = Image.new("RGB", (width * s, height * s), (0, 0, 0))   # premultiplied
        cover = Image.new("L", (width * s, height * s), 0)
        dc, dm = ImageDraw.Draw(colour), ImageDraw.Draw(cover)
        drew = False
        for m in layer.marks:
            if textured and getattr(m, "texture", None) is not None:
                continue
            a = float(m.alpha)
            fill = tuple(int(round(255 * c * a)) for c in m.color)
            alpha = int(round(255 * a))
            cap = _as_capsule(m, plotter_pen_px if layer.plotter else None)
            if cap is not None:  # stipple dots, hatch ticks: two discs and a band, no outline geometry
                (x0, y0), (x1, y1), r = cap
                for cx, cy in ((x0, y0), (x1, y1)):
                    box = [(cx - r) * s, (cy - r) * s, (cx + r) * s, (cy + r) * s]
                    dc.ellipse(box, fill=fill)
                    dm.ellipse(box, fill=alpha)
                length = float(np.hypot(x1 - x0, y1 - y0))
                if length > 0:
                    nx, ny = -(y1 - y0) / length * r, (x1 - x0) / length * r
                    band = [((x0 + nx) * s, (y0 + ny) * s), ((x1 + nx) * s, (y1 + ny) * s),
                            ((x1 - nx) * s, (y1 - ny) * s), ((x0 - nx) * s, (y0 - ny) * s)]
                    dc.polygon(band, fill=fill)
                    dm.polygon(band, fill=alpha)
                drew = True
                continue
            polys = _polys(m, plotter_pen_px if layer.plotter else None)
            for poly in polys:
                pts = [(float(x) * s, float(y) * s) for x, y in poly]
                if len(pts) >= 3:
                    dc.polygon(pts, fill=fill)
                    dm.polygon(pts, fill=alpha)
                    drew = True
        if not drew:
            continue
        c = np.asarray(colour.reduce(s), np.float64)
        a = np.asarray(cover.reduce(s), np.float64) / 255.0
        base[..., :3] = base[..., :3] * (1 - a[..., None]) + c
        base[..., 3] = base[..., 3] * (1 - a) + 255.0 * a
    alpha = base[..., 3:4] / 255.0
    base[..., :3] = np.where(alpha > 0, base[..., :3] / np.maximum(alpha, 1e-12), 0.0)  # straight alpha
    img = np.clip(np.round(base), 0, 255).astype(np.uint8)
    return Image.fromarray(img, "RGBA")
