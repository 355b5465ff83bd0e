"""The same marks drawn by skia-python (a maintained rasterizer from the registry), for the
large-PNG benchmark: our exact-coverage rasterizer is compared with it on speed and on
agreement with cairosvg. Only the bench uses it (``pip install skia-python``)."""

from __future__ import annotations

import numpy as np


def skia_rgba(drawing) -> np.ndarray:
    """(H, W, 4) uint8 RGBA of the drawing's plain marks over a white page, each mark one
    anti-aliased nonzero-winding path of its outline polygons (nprcli.output.png._outlines)."""
    import skia

    from nprcli.output.png import _outlines

    xy, counts, group, colour, alpha, _ = _outlines(drawing.layers, drawing.pen_px)
    surface = skia.Surface(int(drawing.width), int(drawing.height))
    canvas = surface.getCanvas()
    canvas.clear(skia.ColorWHITE)
    starts = np.concatenate([[0], np.cumsum(counts)])
    paths: dict[int, skia.Path] = {}
    for k in np.argsort(group, kind="stable"):
        path = paths.get(int(group[k]))
        if path is None:
            path = paths[int(group[k])] = skia.Path()
            path.setFillType(skia.PathFillType.kWinding)
        path.addPoly([skia.Point(float(x), float(y)) for x, y in xy[starts[k]:starts[k + 1]]], True)
    for g in sorted(paths):   # drawing order
        r, gr, b = (int(round(255 * c)) for c in colour[g])
        canvas.drawPath(paths[g], skia.Paint(AntiAlias=True, Color=skia.Color(r, gr, b, int(round(255 * alpha[g])))))
    return np.ascontiguousarray(surface.makeImageSnapshot().toarray()[..., :4])
