"""SVG output: a page in mm, one Inkscape layer per line set (or pen), deterministic bytes.

Written by hand rather than through svgwrite: svgwrite prints floats like 0.30000000000000004
and numbers ids from a process-wide counter, and byte-identical output is a promise we keep.
Constant-width marks are ``<polyline>``/``<polygon>`` (what a plotter wants); marks whose width
varies are filled outline paths from :mod:`nprcli.outline`.  Textured marks (a line set's
``texture``) are outlines whose width follows the texture's profile along the stroke.
"""

from __future__ import annotations

import base64
import re
import struct
import zlib
from html import escape  # xml.sax.saxutils would pull in urllib (15 ms of start-up)

import numpy as np

from nprcli.marks.outline import fmt_num, polygons_to_svg_path, stroke_polygons
from nprcli.style.shading import Mark


def _hex(color) -> str:
    r, g, b = (int(round(255 * float(c))) for c in color)
    return f"#{r:02x}{g:02x}{b:02x}"


_ZEROS = re.compile(r"\.00(?=[ ,]|$)")               # "2.00" -> "2"
_ZERO = re.compile(r"(\.\d)0(?=[ ,]|$)")            # "1.50" -> "1.5"
_MINUS_ZERO = re.compile(r"(?<![^ ,])-0(?=[ ,]|$)")             # "-0" (from -0.004) -> "0"


def _points(xy: np.ndarray) -> str:
    """'x,y x,y ...' with ``fmt_num``'s text for every number (2 decimals, no trailing zeros,
    never -0), made by one %-format of the whole array: the same text, several times faster."""
    if not len(xy):
        return ""
    if not np.isfinite(xy).all():
        return " ".join(f"{fmt_num(x)},{fmt_num(y)}" for x, y in xy)   # fmt_num says what is wrong
    text = ("%.2f,%.2f " * len(xy))[:-1] % tuple(np.asarray(xy, np.float64).ravel().tolist())
    return _MINUS_ZERO.sub("0", _ZERO.sub(r"\1", _ZEROS.sub("", text)))


def _uniform(w: np.ndarray) -> bool:
    return bool(np.all(np.abs(w - w[0]) <= 1e-3 * max(w[0], 1e-9)))


def mark_element(m: Mark, ident: str, plotter_width: float | None) -> str:
    color = _hex(m.color)
    opacity = "" if m.alpha >= 1 else f' opacity="{fmt_num(m.alpha, 3)}"'
    if getattr(m, "texture", None) is not None and plotter_width is None:
        # SVG cannot texture a stroke: the mark becomes an outline whose width follows the
        # texture's profile (column-average coverage) along the stroke, see strips.profiled_polyline
        from dataclasses import replace

        from nprcli.marks.strips import profiled_polyline
        from nprcli.marks.textures import get_texture
        xy, w = profiled_polyline(m, get_texture(m.texture))
        m = replace(m, xy=xy, width=w)
    if plotter_width is not None or _uniform(m.width):
        width = plotter_width if plotter_width is not None else float(m.width[0])
        if width <= 0:
            return ""
        xy = m.xy[:-1] if m.closed and len(m.xy) > 2 else m.xy
        tag = "polygon" if m.closed and len(m.xy) > 2 else "polyline"
        join = "round" if m.cap == "round" or plotter_width is not None else "round"
        return (f'<{tag} id="{ident}" points="{_points(xy)}" fill="none" stroke="{color}" '
                f'stroke-width="{fmt_num(width, 3)}" stroke-linecap="{m.cap}" '
                f'stroke-linejoin="{join}"{opacity}/>')
    polys = stroke_polygons(m.xy, m.width, closed=m.closed, cap=m.cap)
    if not polys:
        return ""
    return (f'<path id="{ident}" d="{polygons_to_svg_path(polys, fmt_num)}" fill="{color}" '
            f'fill-rule="nonzero" stroke="none"{opacity}/>')


def write_svg(drawing) -> str:
    """The whole document of a :class:`~nprcli.drawing.Drawing` as a string: the background,
    the fill layer's regions and marks, then every layer of marks."""
    width, height = drawing.width, drawing.height
    w_mm, h_mm = drawing.size_mm
    page = f' style="background-color:{drawing.background}"' if drawing.background else ""
    out = ['<?xml version="1.0" encoding="UTF-8"?>',
           f'<svg xmlns="http://www.w3.org/2000/svg" '
           f'xmlns:inkscape="http://www.inkscape.org/namespaces/inkscape" '
           f'xmlns:sodipodi="http://sodipodi.sourceforge.net/DTD/sodipodi-0.dtd" '
           f'xmlns:xlink="http://www.w3.org/1999/xlink" '
           f'width="{fmt_num(w_mm, 3)}mm" height="{fmt_num(h_mm, 3)}mm" '
           f'viewBox="0 0 {width} {height}"{page}>']
    meta = " ".join(f"{k}={v}" for k, v in drawing.meta.items())
    out.append(f"<metadata>{escape(meta, quote=False)}</metadata>")
    out += background_elements(drawing.background, width, height)
    underlay = [el for el in (_underlay_element(u, drawing.pen_px) for u in drawing.fills.underlay) if el]
    if underlay:
        n = drawing.fills.index
        out.append(f'<g id="layer{n}" inkscape:groupmode="layer" inkscape:label="{n} fills">')
        out.extend(underlay)
        out.append("</g>")
    for layer in drawing.layers:
        label = escape(f"{layer.index} {layer.name}", quote=True)
        out.append(f'<g id="layer{layer.index}" inkscape:groupmode="layer" inkscape:label="{label}">')
        for k, m in enumerate(layer.marks):
            el = mark_element(m, f"l{layer.index}s{k}", drawing.pen_px if layer.plotter else None)
            if el:
                out.append(el)
        out.append("</g>")
    out.append("</svg>")
    return "\n".join(out) + "\n"


def background_elements(color: str | None, width: int, height: int) -> list[str]:
    """The page colour, kept out of every drawable path: Inkscape's page colour, and a 1x1
    image stretched over the page for renderers that ignore both it and the root element's
    CSS background (cairosvg). Plotter tools (vpype, the AxiDraw extension) skip images, so
    no page border is plotted."""
    if not color:
        return []
    uri = "data:image/png;base64," + base64.b64encode(solid_png(color)).decode()
    return [f'<sodipodi:namedview id="namedview" pagecolor="{color}" inkscape:pageopacity="1" '
            f'inkscape:document-units="mm"/>',
            f'<image id="background" x="0" y="0" width="{width}" height="{height}" '
            f'preserveAspectRatio="none" image-rendering="optimizeSpeed" sodipodi:insensitive="true" '
            f'xlink:href="{uri}"/>']


def solid_png(color: str) -> bytes:
    """A 1x1 opaque PNG of ``color`` (deterministic bytes: the pixel is stored, not deflated)."""
    from nprcli.style.schema import color_rgb

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    rgb = bytes(int(round(255 * c)) for c in color_rgb(color))
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", 1, 1, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(b"\x00" + rgb, 0)) + chunk(b"IEND", b""))


def _underlay_element(item, pen_px: float | None) -> str:
    """SVG of one fill-layer item: a flat-colour Region or an UnderlayMark."""
    from nprcli.fills.geometry import Region
    if isinstance(item, Region):
        return (f'<path id="{item.ident}" d="{polygons_to_svg_path(item.polygons, fmt_num)}" '
                f'fill="{_hex(item.color)}" fill-rule="evenodd" stroke="none"/>')
    return mark_element(item.mark, item.ident, pen_px if item.plotter else None)
