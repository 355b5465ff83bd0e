"""PNG output: the SVG's geometry with exact-coverage anti-aliasing, composited as SVG viewers do.

Every mark becomes its outline polygons (nprcli.marks.outline; two-point round-capped marks,
stipple dots and hatch ticks, are capsules built all at once) and nprcli.output.raster gives
the exact area of each mark in every pixel it touches, band of rows by band. Marks are then
composited one over the other in drawing order (source-over, as each SVG element is), over the
fills' raster and the background: only the pixels with ink are computed, so time and memory
follow the ink, not the image size. Textured marks (nprcli.marks.strips) are sampled from
their texture at 4 x 4 samples per pixel under the strips and go in as one mark per layer,
below the layer's plain marks.
"""

from __future__ import annotations

import numpy as np
from PIL import Image

from nprcli.marks.outline import stroke_outlines
from nprcli.output.raster import capsule_polygons, coverage
from nprcli.style.schema import color_rgb
from nprcli.style.shading import Layer

TEXTURE_SAMPLES = 4  # per pixel and axis, for textured marks
TOLERANCE = 0.02  # px: chord error of the arcs of round caps and joins
BASE_ROWS = 256  # rows per band where the fills' raster is composited over the background


def _outlines(layers, plotter_pen_px):
    """Every plain (untextured) mark's outline polygons, and the textured marks per layer.

    Returns (xy, counts, group) for raster.coverage with group = the mark's place in
    the drawing order; per order slot its (straight colour, alpha); and [(slot, marks)] of the
    textured marks, one slot per layer that has them, below that layer's plain marks.
    Two-point round-capped marks of one width (stipple dots, hatch ticks) are capsules, built
    all at once; the other marks' outlines come from outline.stroke_outlines.
    """
    strokes, stroke_group = [], []
    caps, cap_r, cap_group = [], [], []
    colour, alpha, textured = [], [], []
    for layer in layers:
        width = plotter_pen_px if layer.plotter else None
        tex = [] if layer.plotter else [m for m in layer.marks if getattr(m, "texture", None) is not None]
        if tex:
            textured.append((len(colour), tex))
            colour.append((0.0, 0.0, 0.0))
            alpha.append(1.0)
        for m in layer.marks:
            if tex and getattr(m, "texture", None) is not None:
                continue
            slot = len(colour)
            colour.append(m.color)
            alpha.append(m.alpha)
            if not (m.alpha > 0):
                continue
            if m.cap == "round" and len(m.xy) == 2:
                w0, w1 = (float(m.width[0]), float(m.width[-1])) if width is None else (width, width)
                if w0 > 0 and abs(w0 - w1) <= 1e-9 * w0:  # exactly a capsule
                    caps.append(m.xy)
                    cap_r.append(0.5 * w0)
                    cap_group.append(slot)
                    continue
            strokes.append((m.xy, m.width if width is None else np.full(len(m.xy), width), m.closed, m.cap))
            stroke_group.append(slot)
    xy, _, counts, owner = stroke_outlines(strokes, TOLERANCE)
    groups = np.asarray(stroke_group, np.int64)[owner]
    if caps:
        c = np.asarray(caps, np.float64).reshape(-1, 2, 2)
        cxy, _, ccount = capsule_polygons(c[:, 0], c[:, 1], np.asarray(cap_r), TOLERANCE)
        xy = np.concatenate([xy, cxy])
        counts = np.concatenate([counts, ccount])
        groups = np.concatenate([groups, np.asarray(cap_group, np.int64)])
    return (xy, counts, groups, np.asarray(colour, np.float64).reshape(-1, 3),
            np.asarray(alpha, np.float64), textured)


def _base(pix, bg, underlay):
    """Premultiplied colour (K, 3) and alpha (K,) in 0..1 of the background and the fills'
    raster (straight alpha, composited over the background) at flat pixel indices ``pix``."""
    rgb = np.broadcast_to(bg[:3] * bg[3], (len(pix), 3)).copy()
    a = np.full(len(pix), bg[3])
    if underlay is not None:
        u = underlay.reshape(-1, 4)[pix]
        ua = u[:, 3]
        rgb = rgb * (1 - ua[:, None]) + u[:, :3] * ua[:, None]
        a = a * (1 - ua) + ua
    return rgb, a


def _over(pix, order, a, pm):
    """Source-over of the contributions at each pixel, in drawing order. ``pix`` sorted, and
    ``order`` ascending within each pixel; ``a`` coverage x alpha, ``pm`` premultiplied colour.
    Returns (pixels, premultiplied colour, alpha, transmittance = 1 - alpha)."""
    start = np.flatnonzero(np.r_[True, pix[1:] != pix[:-1]])
    if len(start) == len(pix):  # one mark per pixel: nothing to composite
        return pix, pm, a, 1.0 - a
    # T_k, what is left of mark k under the marks drawn after it at the same pixel: the product
    # of (1 - a_j) over j > k, summed as logs (a = 1 hides everything below: exp(-690) = 0)
    lg = np.log(np.maximum(1.0 - a, 1e-300))
    cs = np.cumsum(lg)
    n = np.diff(np.r_[start, len(pix)])
    end = start + n - 1
    total = np.repeat(cs[end], n)
    after = np.exp(total - cs)
    colour = np.add.reduceat(pm * after[:, None], start, axis=0)
    trans = np.exp(cs[end] - np.r_[0.0, cs][start])
    return pix[start], colour, 1.0 - trans, trans


def render_png(drawing) -> Image.Image:
    """RGBA image of a :class:`~nprcli.drawing.Drawing` (opaque when there is a background):
    the fills' raster composited over the background, then every layer of marks."""
    return Image.fromarray(render_pixels(drawing), "RGBA")


def render_pixels(drawing) -> np.ndarray:
    """(H, W, 4) uint8 straight-alpha RGBA pixels of ``render_png``'s image."""
    return rasterize_pixels(drawing.layers, drawing.width, drawing.height, drawing.background, drawing.pen_px,
                            drawing.fills.raster)


def rasterize(layers: list[Layer], width: int, height: int, background: str | None,
              plotter_pen_px: float | None = None, underlay: np.ndarray | None = None) -> Image.Image:
    """RGBA image of layers of marks (see ``rasterize_pixels``)."""
    return Image.fromarray(rasterize_pixels(layers, width, height, background, plotter_pen_px, underlay), "RGBA")


def rasterize_pixels(layers: list[Layer], width: int, height: int, background: str | None,
                     plotter_pen_px: float | None = None, underlay: np.ndarray | None = None) -> np.ndarray:
    """(H, W, 4) uint8 straight-alpha RGBA pixels of layers of marks. ``underlay``: (H, W, 4)
    float RGBA in 0..1, straight alpha (fills), composited over the background below the lines."""
    bg = np.array([*color_rgb(background), 1.0]) if background else np.zeros(4)
    out = np.empty((height, width, 4), np.uint8)
    if underlay is None:   # one 4-byte word per pixel: a fill, 10 times faster than broadcasting bytes
        out.reshape(-1).view(np.uint32).fill(np.round(bg * 255.0).astype(np.uint8).view(np.uint32)[0])
    else:
        for y0 in range(0, height, BASE_ROWS):
            u = np.asarray(underlay[y0:y0 + BASE_ROWS], np.float64)
            a = u[..., 3:4]
            premult = bg[:3] * bg[3] * (1 - a) + u[..., :3] * a
            alpha = bg[3] * (1 - a) + a
            rgb = np.where(alpha > 0, premult / np.maximum(alpha, 1e-12), 0.0)
            out[y0:y0 + BASE_ROWS, :, :3] = np.clip(np.round(rgb * 255.0), 0, 255)
            out[y0:y0 + BASE_ROWS, :, 3] = np.clip(np.round(alpha[..., 0] * 255.0), 0, 255)
    xy, counts, group, colour, alpha, textured = _outlines(layers, plotter_pen_px)
    tex = []
    for slot, marks in textured:
        from nprcli.marks.strips import textured_coverage
        pix, cov, pm = textured_coverage(marks, width, height, TEXTURE_SAMPLES)
        tex.append((slot, pix, cov, pm))
    nslot = len(colour)
    flat = out.reshape(-1, 4)

    def composite(pix, order, a, pm):
        keep = a > 0
        pix, order, a, pm = pix[keep], order[keep], a[keep], pm[keep]
        if len(pix) == 0:
            return
        pix, pm, a, trans = _over(pix, order, a, pm)
        brgb, ba = _base(pix, bg, underlay)
        pm = pm + brgb * trans[:, None]
        a = a + ba * trans
        rgb = np.where(a[:, None] > 0, pm / np.maximum(a[:, None], 1e-12), 0.0)
        flat[pix, :3] = np.clip(np.round(rgb * 255.0), 0, 255)
        flat[pix, 3] = np.clip(np.round(a * 255.0), 0, 255)

    def textured_in(lo, hi):
        """The textured contributions to the pixels lo <= pix < hi."""
        parts = []
        for slot, pix, cov, pm in tex:
            i, j = np.searchsorted(pix, [lo, hi])
            if j > i:
                parts.append((pix[i:j], np.full(j - i, slot), cov[i:j], pm[i:j]))
        return parts

    def merged(parts):
        if len(parts) == 1:
            return parts[0]
        pix, order, a, pm = (np.concatenate([p[k] for p in parts]) for k in range(4))
        s = np.argsort(pix * nslot + order, kind="stable")
        return pix[s], order[s], a[s], pm[s]

    done = 0  # the textured contributions to pixels below this index are composited
    for pix, grp, cov in coverage(xy, counts, group, width, height):
        a = cov * alpha[grp]
        part = (pix, grp, a, colour[grp] * a[:, None])
        if tex:
            hi = (int(pix[-1]) // width + 1) * width  # to the end of the band's last row
            part = merged(textured_in(done, hi) + [part])
            done = hi
        composite(*part)
    rest = textured_in(done, width * height)
    if rest:
        composite(*merged(rest))
    return out
