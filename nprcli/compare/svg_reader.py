"""Reading the lines of an npr SVG: polylines and polygons as drawn, filled outline paths
(variable-width strokes, fill regions) as their boundaries."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET

import numpy as np

from nprcli.compare.lines import ANY_TYPE, DrawingLines, LayerLines, WidthMean
from nprcli.errors import NprError

_SVG = "{http://www.w3.org/2000/svg}"
_LABEL = "{http://www.inkscape.org/namespaces/inkscape}label"
_SODIPODI = "{http://sodipodi.sourceforge.net/DTD/sodipodi-0.dtd}"
_PATH_CHARS = re.compile(r"[^MLZ0-9eE.,\s+-]")  # npr writes absolute M, L and Z only
_META = re.compile(r"(\w+)=(.*?)(?= \w+=|$)")


def _numbers(text: str, name: str) -> np.ndarray:
    """'x,y x,y ...' (commas or spaces) -> (N, 2)."""
    try:
        xy = np.array(text.replace(",", " ").split(), np.float64)
    except ValueError:
        raise NprError(f"{name}: not an npr drawing (bad coordinates '{text[:40]}')") from None
    if len(xy) % 2 or not np.isfinite(xy).all():
        raise NprError(f"{name}: not an npr drawing (bad coordinates '{text[:40]}')")
    return xy.reshape(-1, 2)


def _closed(xy: np.ndarray) -> np.ndarray:
    """The ring (N + 1, 2) of a polygon (N, 2): its first point repeated at the end."""
    return np.vstack([xy, xy[:1]]) if len(xy) > 1 else xy


def path_polygons(d: str, name: str) -> list[np.ndarray]:
    """The subpaths of path data 'M x,y L x,y ... Z M ...', each (N, 2), closed ones as rings."""
    bad = _PATH_CHARS.search(d)
    if bad:
        raise NprError(f"{name}: not an npr drawing (path command '{bad.group()}'; npr writes M, L and Z)")
    out = []
    for sub in d.split("M")[1:]:
        xy = _numbers(sub.replace("L", " ").replace("Z", " "), name)
        if len(xy):
            out.append(_closed(xy) if "Z" in sub else xy)
    return out


def _meta(root) -> dict | None:
    el = root.find(_SVG + "metadata")
    text = (el.text or "").strip() if el is not None else ""
    if not text.startswith("generator=npr"):
        return None
    return {k: v for k, v in _META.findall(text)}


def _background(root) -> str | None:
    """The page colour: a background rectangle's fill, Inkscape's page colour or the root's CSS."""
    for el in root:
        if el.tag == _SVG + "rect" and el.get("id") == "background":
            return el.get("fill")
        if el.tag == _SODIPODI + "namedview" and el.get("pagecolor"):
            return el.get("pagecolor")
    css = re.search(r"background-color:\s*([^;]+)", root.get("style", ""))
    return css.group(1).strip() if css else None


def _layer_name(g) -> str:
    label = g.get(_LABEL) or g.get("id") or ""
    head, _, rest = label.partition(" ")
    return rest if head.isdigit() and rest else label


def _number(el, key: str, default: str, name: str) -> float:
    try:
        return float(el.get(key, default))
    except ValueError:
        raise NprError(f"{name}: not an npr drawing (bad {key} '{el.get(key)}')") from None


def _read_layer(g, name: str) -> LayerLines:
    layer = LayerLines(_layer_name(g))
    widths = WidthMean()
    for el in g:
        tag = el.tag.removeprefix(_SVG)
        if tag in ("polyline", "polygon"):
            xy = _numbers(el.get("points", ""), name)
            if tag == "polygon":
                xy = _closed(xy)
            layer.polylines.append(xy)
            layer.colors.add(el.get("stroke", "none"))
            widths.add(xy, _number(el, "stroke-width", "1", name))
        elif tag == "path":
            polys = path_polygons(el.get("d", ""), name)
            layer.polylines.extend(polys)
            layer.colors.add(el.get("fill", "none"))
        else:
            raise NprError(f"{name}: not an npr drawing (unexpected <{tag}> in layer '{layer.name}')")
        opacity = _number(el, "opacity", "1", name)
        if opacity < 1:
            layer.opacities.add(opacity)
    layer.types = [ANY_TYPE] * len(layer.polylines)
    layer.width = widths.mean()
    return layer


def read_svg(data: bytes, name: str) -> DrawingLines:
    """The layers of an npr SVG document (bytes); NprError naming ``name`` if it is not one."""
    try:
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        raise NprError(f"{name}: not an npr drawing (the SVG does not parse: {exc})") from None
    meta = _meta(root) if root.tag == _SVG + "svg" else None
    if meta is None:
        raise NprError(f"{name}: not an npr drawing (no npr metadata in the SVG)")
    try:
        _, _, width, height = (float(v) for v in root.get("viewBox", "").split())
    except ValueError:
        raise NprError(f"{name}: not an npr drawing (no viewBox)") from None
    layers = [_read_layer(g, name) for g in root.findall(_SVG + "g")]
    page = {"size": f"{root.get('width')} x {root.get('height')}", "background": _background(root)}
    return DrawingLines(name, "svg", width, height, layers, page, meta)
