"""Reading the lines of an npr JSON document: the strokes line sets draw, in each line set that
draws them (the SVG's layers), with their line types."""

from __future__ import annotations

import json

import numpy as np

from nprcli.compare.lines import DrawingLines, LayerLines, WidthMean
from nprcli.errors import NprError


def _line_sets(stroke: dict) -> list[dict]:
    if "line_sets" in stroke:
        return stroke["line_sets"]
    if "line_set" in stroke:
        return [{"name": stroke["line_set"], "width": stroke.get("width", 1.0), "color": stroke.get("color")}]
    return []  # no line set draws it


def _closed(xy: np.ndarray) -> np.ndarray:
    """A closed stroke's points (N, 2) ending on the first one."""
    return np.vstack([xy, xy[:1]]) if len(xy) > 2 and not np.array_equal(xy[0], xy[-1]) else xy


def _typed_pieces(xy: np.ndarray, stroke: dict) -> list[tuple[str, np.ndarray]]:
    """(type, polyline) pieces of a stroke: one, or one per entry of a joined stroke's
    ``parts`` (each from its start point to the next one's, so the pieces meet)."""
    parts = stroke.get("parts") or []
    if not parts:
        return [(str(stroke["type"]), xy)]
    starts = [min(max(int(p["start"]), 0), len(xy) - 1) for p in parts] + [len(xy) - 1]
    return [(str(p["type"]), xy[a:max(b, a) + 1]) for p, a, b in zip(parts, starts, starts[1:])]


def read_json(data: bytes, name: str) -> DrawingLines:
    """The layers of an npr JSON document (bytes); NprError naming ``name`` if it is not one."""
    try:
        doc = json.loads(data)
    except (ValueError, UnicodeDecodeError) as exc:
        raise NprError(f"{name}: not an npr drawing (the JSON does not parse: {exc})") from None
    meta = doc.get("meta") if isinstance(doc, dict) else None
    if not (isinstance(meta, dict) and str(meta.get("generator", "")).startswith("npr")
            and isinstance(doc.get("strokes"), list)):
        raise NprError(f"{name}: not an npr drawing (no npr metadata and strokes in the JSON)")
    layers: dict[str, LayerLines] = {}
    widths: dict[str, WidthMean] = {}
    for k, stroke in enumerate(doc["strokes"]):
        try:
            sets = _line_sets(stroke)
            if not sets:
                continue
            points = np.asarray(stroke["points"], np.float64).reshape(-1, 2)
            xy = _closed(points) if stroke.get("closed") else points
            pieces = _typed_pieces(xy, stroke)
            for st in sets:
                layer = layers.setdefault(st["name"], LayerLines(st["name"]))
                for kind, piece in pieces:
                    layer.polylines.append(piece)
                    layer.types.append(kind)
                layer.colors.add(str(st["color"]))
                widths.setdefault(st["name"], WidthMean()).add(points, st["width"])
        except (KeyError, TypeError, ValueError) as exc:
            raise NprError(f"{name}: not an npr drawing (stroke {k}: {type(exc).__name__}: {exc})") from None
    for key, layer in layers.items():
        layer.width = widths[key].mean()
    try:
        width, height = float(doc["width"]), float(doc["height"])
    except (KeyError, TypeError, ValueError):
        raise NprError(f"{name}: not an npr drawing (no page width and height)") from None
    return DrawingLines(name, "json", width, height, list(layers.values()), {}, dict(meta))
