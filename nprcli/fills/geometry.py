"""What fills draw, as geometry: flat-colour regions and marks for the fill layer, a raster
for PNG, and layers of marks (hatching, stippling) drawn like strokes."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from nprcli.style.shading import Layer, Mark


@dataclass
class Region:
    """A flat-colour area in image pixels (a toon band): ``polygons`` are closed loops (K, 2),
    last point not repeated, filled with the even-odd rule."""

    ident: str
    polygons: list[np.ndarray]
    color: tuple[float, float, float]


@dataclass
class UnderlayMark:
    """A mark drawn in the fill layer under the lines (an engraving line)."""

    ident: str
    mark: Mark
    plotter: bool = False


@dataclass
class FillOutput:
    """What the fill stages made: ``raster`` (H, W, 4) float straight-alpha RGBA in 0..1 for
    PNG (None: nothing); ``underlay`` the vector geometry of the fill layer (Regions and
    UnderlayMarks, in drawing order); ``layers`` marks that are strokes like any other (hatch
    lines, stipple dots) and draw below the line layers; ``index`` the fill layer's number
    among the SVG's layers (given by drawing.compose; 0 = not numbered yet)."""

    raster: np.ndarray | None = None
    underlay: list = field(default_factory=list)
    layers: list[Layer] = field(default_factory=list)
    index: int = 0
