"""JSON output: every stroke, visible or hidden, with per-point data, for tests and tools.

A stroke that line sets draw lists each of them under ``line_sets`` (name, per-point width,
colour), in style order; ``line_set``, ``width`` and ``color`` repeat the first of them. The
document's ``version`` is the format's (JSON_VERSION); :func:`json_schema` describes it.
"""

from __future__ import annotations

import json

import numpy as np

JSON_VERSION = 1   # the JSON format's version: raised when a field changes meaning or goes


def _r(a: np.ndarray, digits: int = 4) -> list:
    out = np.round(np.asarray(a, np.float64), digits)
    out[out == 0] = 0.0  # no -0.0
    return out.tolist()


def json_document(drawing) -> dict:
    """The JSON document of a :class:`~nprcli.drawing.Drawing` as plain lists and dicts."""
    items = []
    for s, styled in zip(drawing.strokes, drawing.styled):
        item = {"type": s.kind, "qi": s.qi, "closed": s.closed, "object": s.obj,
                "points": _r(s.xy), "depth": _r(s.depth, 6), "face": s.face.tolist()}
        if s.parts:
            item["parts"] = [{"type": kind, "start": int(start)} for start, kind in s.parts]
        if styled:
            sets = [{"name": st.line_set, "width": _r(st.width), "color": st.color} for st in styled]
            item.update({"line_set": sets[0]["name"], "width": sets[0]["width"], "color": sets[0]["color"],
                         "line_sets": sets})
        items.append(item)
    from nprcli import __version__
    w_mm, h_mm = drawing.size_mm
    page = {"width_mm": round(float(w_mm), 4), "height_mm": round(float(h_mm), 4), "dpi": float(drawing.dpi)}
    return {"version": JSON_VERSION, "width": drawing.width, "height": drawing.height, "page": page,
            "meta": dict(drawing.meta, npr_version=__version__), "strokes": items}


def json_schema() -> dict:
    """JSON Schema (draft 2020-12) of the JSON output, format version JSON_VERSION (``npr
    schema json``)."""
    from nprcli.lines.types import LINE_TYPES
    num, count = {"type": "number"}, {"type": "integer", "minimum": 0}
    numbers = {"type": "array", "items": num}
    colour = {"type": "string", "pattern": "^#[0-9a-f]{6}$"}
    point = {"type": "array", "prefixItems": [num, num], "items": False, "minItems": 2, "maxItems": 2}
    line_set = _object({"name": {"type": "string"}, "width": numbers, "color": colour},
                       "how one line set draws the stroke: per-point width in px, colour")
    stroke = _object({
        "type": {"enum": list(LINE_TYPES), "description": "line type"},
        "qi": dict(count, description="quantitative invisibility: surfaces in front (0 = visible)"),
        "closed": {"type": "boolean", "description": "the last point repeats the first"},
        "object": dict(count, description="index of the mesh object the stroke lies on"),
        "points": {"type": "array", "items": point, "minItems": 1, "description": "(x, y) px, y down"},
        "depth": dict(numbers, description="per point: distance along the view direction"),
        "face": {"type": "array", "items": {"type": "integer"}, "description": "per point: mesh face"},
    }, "one stroke, visible or hidden, with per-point data",
        optional={"parts": {"type": "array", "minItems": 2, "items": _object(
                      {"type": {"enum": list(LINE_TYPES)}, "start": count},
                      "from point ``start`` on (to the next part's start point) the line is of this type"),
                      "description": "a stroke joined from lines of several types (its ``type`` is "
                                     "the longest's), in order along it"},
                  "line_set": {"type": "string", "description": "the first line set drawing it"},
                  "width": dict(numbers, description="the first line set's per-point width, px"),
                  "color": colour,
                  "line_sets": {"type": "array", "items": {"$ref": "#/$defs/line_set"}, "minItems": 1,
                                "description": "every line set drawing the stroke, in style order"}})
    meta = {"type": "object", "required": ["generator", "npr_version"],
            "properties": {"generator": {"type": "string"}, "npr_version": {"type": "string"},
                           "model": {"type": "string"}, "style": {"type": "string"},
                           "style_hash": {"type": "string"}, "seed": {"type": "integer"}},
            "description": "generator, npr version, model file, style, style hash, seed"}
    page = _object({"width_mm": num, "height_mm": num, "dpi": num}, "the page in mm and its resolution")
    root = _object({
        "version": {"const": JSON_VERSION, "description": "the format's version (not npr's)"},
        "width": dict(count, description="image width in px"),
        "height": dict(count, description="image height in px"),
        "page": page, "meta": meta,
        "strokes": {"type": "array", "items": {"$ref": "#/$defs/stroke"}},
    }, "an npr drawing: every stroke of the view")
    return {"$schema": "https://json-schema.org/draft/2020-12/schema",
            "$id": f"https://npr.invalid/drawing-{JSON_VERSION}.schema.json", "title": "npr drawing",
            **root, "$defs": {"stroke": stroke, "line_set": line_set}}


def _object(props: dict, description: str, optional: dict | None = None) -> dict:
    """An object schema: ``props`` required, ``optional`` allowed, nothing else."""
    return {"type": "object", "description": description, "required": list(props),
            "properties": {**props, **(optional or {})}, "additionalProperties": False}


def encode_json(doc: dict) -> bytes:
    return (json.dumps(doc, separators=(",", ":"), sort_keys=False) + "\n").encode()
