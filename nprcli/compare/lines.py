"""What a drawing file draws: layers of polylines in pixels, with their styling summarized."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

ANY_TYPE = "*"  # the line type where the file does not record it (SVG)


@dataclass
class LayerLines:
    """One SVG layer or JSON line set.

    name: the layer's name (an SVG label without its leading number: ``"visible"``); polylines:
    each (N, 2) px, a closed one ending on its first point; types: per polyline its line type,
    ``ANY_TYPE`` in SVG; colors: every colour the layer draws in; width: length-weighted mean
    width in px of its constant-width lines (None if it has none; SVG outlines of
    variable-width strokes are geometry); opacities: every opacity below 1 it uses.
    """

    name: str
    polylines: list[np.ndarray] = field(default_factory=list)
    types: list[str] = field(default_factory=list)
    colors: set[str] = field(default_factory=set)
    width: float | None = None
    opacities: set[float] = field(default_factory=set)


@dataclass
class DrawingLines:
    """A drawing file read for comparison.

    source: the name used in messages; format: ``"svg"`` or ``"json"``; width, height: the
    page in px; layers: in drawing order; page: page styling (size in mm, background);
    meta: the generator's metadata (model, style, style hash, seed).
    """

    source: str
    format: str
    width: float
    height: float
    layers: list[LayerLines]
    page: dict = field(default_factory=dict)
    meta: dict = field(default_factory=dict)


class WidthMean:
    """A length-weighted mean width over the polylines added (a plain mean if all are points)."""

    def __init__(self):
        self.count = 0
        self.length = 0.0
        self.weighted = 0.0
        self.plain = 0.0

    def add(self, xy: np.ndarray, width) -> None:
        """xy (N, 2) px; width a scalar or (N,) px per point."""
        if not len(xy):
            return
        w = np.broadcast_to(np.asarray(width, np.float64), (len(xy),))
        seg = np.hypot(*np.diff(xy, axis=0).T)
        self.count += 1
        self.length += float(seg.sum())
        self.weighted += float((seg * (w[:-1] + w[1:]) / 2).sum())
        self.plain += float(w.mean())

    def mean(self) -> float | None:
        if self.count == 0:
            return None
        return self.weighted / self.length if self.length > 0 else self.plain / self.count
