"""JSON output: every stroke, visible or hidden, with per-point data, for tests and tools.

A stroke that line sets draw lists each of them under ``line_sets`` (name, per-point width,
colour), in style order; ``line_set``, ``width`` and ``color`` repeat the first of them.
"""

from __future__ import annotations

import json

import numpy as np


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
        if styled:
            sets = [{"name": st.line_set, "width": _r(st.width), "color": st.color} for st in styled]
            item.update({"line_set": sets[0]["name"], "width": sets[0]["width"], "color": sets[0]["color"],
                         "line_sets": sets})
        items.append(item)
    return {"width": drawing.width, "height": drawing.height, "meta": drawing.meta, "strokes": items}


def encode_json(doc: dict) -> bytes:
    return (json.dumps(doc, separators=(",", ":"), sort_keys=False) + "\n").encode()
