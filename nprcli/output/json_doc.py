"""JSON output: every stroke, visible or hidden, with per-point data, for tests and tools."""

from __future__ import annotations

import json

import numpy as np

from nprcli.visibility.strokes import Stroke


def _r(a: np.ndarray, digits: int = 4) -> list:
    out = np.round(np.asarray(a, np.float64), digits)
    out[out == 0] = 0.0  # no -0.0
    return out.tolist()


def drawing_json(strokes: list[Stroke], width: int, height: int, styled: dict, meta: dict) -> str:
    """styled: stroke index -> {"line_set", "width" (N,), "color"} for strokes a line set draws."""
    items = []
    for i, s in enumerate(strokes):
        item = {"type": s.kind, "qi": s.qi, "closed": s.closed, "object": s.obj,
                "points": _r(s.xy), "depth": _r(s.depth, 6), "face": s.face.tolist()}
        if i in styled:
            item.update(styled[i])
        items.append(item)
    doc = {"width": width, "height": height, "meta": meta, "strokes": items}
    return json.dumps(doc, separators=(",", ":"), sort_keys=False) + "\n"
