"""A Drawing: one view of a render, between styling and output.

It holds the page, the layers of styled marks, every stroke the pipeline made (visible and
hidden, with per-point data), how each line set draws each stroke, the fill geometry and the
stats. SVG, PNG and JSON are pure functions of it, so the three always show the same strokes in
the same line sets: a stroke appears in every line set that selects it.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from nprcli.camera import Camera
from nprcli.fills.geometry import FillOutput
from nprcli.style.shading import Layer
from nprcli.visibility.strokes import Stroke

FORMATS = ("svg", "png", "json")


@dataclass
class StyledStroke:
    """How one line set draws one stroke: its name, per-point width (N,) in px, colour."""

    line_set: str
    width: np.ndarray
    color: str


@dataclass
class Drawing:
    """One rendered view.

    width, height: image size in px; dpi and background: the page; layers: fill layers then
    line layers, numbered 1, 2, ... in drawing order; strokes: every stroke of the view;
    styled: per stroke, the line sets that draw it (empty for strokes no line set selects);
    fills: the fill geometry; meta: generator, model, style, style hash, seed; pen_px: the
    plotter pen width in px (None outside plotter mode); stats: stage times and counters;
    page_mm: the paper's (width, height) in mm when the page is a paper size (None: the
    image's px at dpi).
    """

    width: int
    height: int
    dpi: float
    background: str | None
    layers: list[Layer]
    strokes: list[Stroke]
    styled: list[list[StyledStroke]]
    fills: FillOutput
    meta: dict
    camera: Camera
    pen_px: float | None = None
    stats: dict = field(default_factory=dict)
    page_mm: tuple[float, float] | None = None

    @property
    def size_mm(self) -> tuple[float, float]:
        """The page's (width, height) in mm: the paper, or the image's pixels at ``dpi``."""
        if self.page_mm is not None:
            return self.page_mm
        return self.width * 25.4 / self.dpi, self.height * 25.4 / self.dpi

    def to_svg(self) -> bytes:
        """The SVG document (deterministic bytes)."""
        from nprcli.output.svg import write_svg
        return write_svg(self).encode()

    def image(self):
        """The PIL image the PNG holds (anti-aliased, RGBA)."""
        from nprcli.output.png import render_png
        return render_png(self)

    def to_png(self) -> bytes:
        """The PNG file of ``image()`` (RGBA, 8 bits), deflated on several threads (for runs of
        one colour when there are no fills: lines on a plain ground)."""
        from nprcli.output.png import render_pixels
        from nprcli.output.png_encode import encode_png
        return encode_png(render_pixels(self), runs=self.fills.raster is None)

    def to_json(self) -> dict:
        """Every stroke with its per-point pixels, depth and faces, and for each line set that
        draws it the widths and colour (see docs/api.md)."""
        from nprcli.output.json_doc import json_document
        return json_document(self)

    def encode(self, fmt: str) -> bytes:
        """The drawing as ``fmt`` (one of FORMATS) bytes."""
        if fmt == "svg":
            return self.to_svg()
        if fmt == "png":
            return self.to_png()
        if fmt == "json":
            from nprcli.output.json_doc import encode_json
            return encode_json(self.to_json())
        raise ValueError(f"unknown format '{fmt}' (known: {', '.join(FORMATS)})")

    def save(self, path: str | os.PathLike, format: str | None = None) -> None:
        """Write to ``path`` (the format from ``format`` or the extension), atomically: a
        failed write leaves any old file as it was."""
        from nprcli.output.atomic import write_atomic
        from nprcli.output.formats import format_of
        write_atomic(path, self.encode(format_of(str(path), format)))


def compose(fill_layers: list[Layer], line_layers: list[Layer], fills: FillOutput | None = None) -> list[Layer]:
    """Fill layers under line layers, numbered 1, 2, ... once, in drawing order (the SVG layer
    ids and labels, and the plotter's pen order). The fill layer of ``fills`` (its regions
    and underlay marks), when it has any, draws first and is number 1 (``fills.index``): no
    two layers share a number, so vpype keeps each apart."""
    first = 1
    if fills is not None and fills.underlay:
        fills.index, first = 1, 2
    layers = list(fill_layers) + list(line_layers)
    for i, layer in enumerate(layers):
        layer.index = i + first
    return layers
