"""Geometric comparison of two npr drawings (SVG or JSON): ``npr diff`` and golden-file tests.

    from nprcli.compare import compare, read_drawing
    result = compare(read_drawing("a.svg"), read_drawing("b.svg"), tolerance=0.5)
    result.match, result.max_deviation, result.missing_length

Lines are compared as geometry, per layer and line type; styling (colours, widths, layer names)
is reported beside it. See :func:`nprcli.compare.diff.compare`. The names below are imported
on first use, so the command line can name the default tolerance without loading numpy.
"""

from __future__ import annotations

DEFAULT_TOLERANCE = 0.5  # px: lines this close look the same at 1:1

_PUBLIC = {
    "Comparison": "nprcli.compare.diff",
    "GroupFigures": "nprcli.compare.diff",
    "compare": "nprcli.compare.diff",
    "DrawingLines": "nprcli.compare.lines",
    "LayerLines": "nprcli.compare.lines",
    "read_drawing": "nprcli.compare.read",
    "StyleDifference": "nprcli.compare.styling",
    "overlay_png": "nprcli.compare.overlay",
    "report": "nprcli.compare.report",
}

__all__ = ["DEFAULT_TOLERANCE", *sorted(_PUBLIC)]


def __getattr__(name: str):
    if name in _PUBLIC:
        import importlib
        value = getattr(importlib.import_module(_PUBLIC[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'nprcli.compare' has no attribute '{name}'")
