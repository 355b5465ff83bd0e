"""Pages: a paper size in mm, and the image in pixels that fills it at ``page.dpi``.

``a4`` is 210 x 297 mm, so at 96 dpi the image is 794 x 1123 px (pixels = mm / 25.4 * dpi,
rounded) and the SVG says ``width="210mm" height="297mm"``. A margin in mm becomes a fraction
of the width and one of the height, so the drawing keeps that distance from every edge.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from nprcli.errors import NprError

# portrait (width, height) mm of the named papers, for npr render's --page and npr sheet's
PAPERS = {"a5": (148.0, 210.0), "a4": (210.0, 297.0), "a3": (297.0, 420.0),
          "letter": (215.9, 279.4), "legal": (215.9, 355.6),
          "a2": (420.0, 594.0), "a1": (594.0, 841.0), "a0": (841.0, 1189.0), "tabloid": (279.4, 431.8)}
_CUSTOM = re.compile(r"^(\d+(?:\.\d*)?)x(\d+(?:\.\d*)?)mm$")
MAX_PX = 32768
DEFAULT_PX = (1024, 1024)


def paper_mm(paper: str, landscape: bool = False) -> tuple[float, float]:
    """(width, height) in mm of a paper name (``a4``, ``letter``, ...) or ``WxHmm``
    (``300x200mm``): named papers are portrait unless ``landscape``, which puts the long side
    across. Raises ValueError naming the known papers."""
    key = paper.strip().lower().replace(" ", "")
    if key in PAPERS:
        w, h = PAPERS[key]
    else:
        m = _CUSTOM.match(key)
        if not m or float(m.group(1)) <= 0 or float(m.group(2)) <= 0:
            raise ValueError(f"unknown paper '{paper}' (known: {', '.join(PAPERS)}, or WxHmm such as 300x200mm)")
        w, h = float(m.group(1)), float(m.group(2))
    if landscape:
        w, h = max(w, h), min(w, h)
    return w, h


@dataclass(frozen=True)
class PageLayout:
    """The image of a page: ``width`` x ``height`` px; ``size_mm`` the paper (width, height) in
    mm, or None when the size is given in pixels (the SVG is then px * 25.4 / dpi mm);
    ``margin`` the camera fit's margin, a fraction of the image or (of the width, of the height)."""

    width: int
    height: int
    size_mm: tuple[float, float] | None
    margin: float | tuple[float, float]


def page_layout(page, size: tuple[int, int] | None = None, margin: float | None = None) -> PageLayout:
    """The layout of a style's ``page``. ``size`` (px) and ``margin`` (a fraction) are
    overrides that win over the page's paper and margins (the CLI's --size and --margin)."""
    size_mm = None
    if size is not None:
        width, height = size
    elif page.paper is not None:
        try:
            size_mm = paper_mm(page.paper, page.landscape)
        except ValueError as exc:
            raise NprError(f"page: {exc}") from None
        width, height = (max(1, int(round(v / 25.4 * page.dpi))) for v in size_mm)
        if max(width, height) > MAX_PX:
            raise NprError(f"page: {page.paper} at {page.dpi:g} dpi is {width}x{height} px "
                           f"(at most {MAX_PX} a side): lower page.dpi")
    else:
        width, height = page.size or DEFAULT_PX
    width, height = int(width), int(height)
    if margin is None and page.margin_mm is not None:
        px = page.margin_mm / 25.4 * page.dpi
        margin = (px / width, px / height)
        if max(margin) >= 0.5:
            raise NprError(f"page: a margin of {page.margin_mm:g} mm leaves no room on a "
                           f"{width * 25.4 / page.dpi:.0f} x {height * 25.4 / page.dpi:.0f} mm page")
    elif margin is None:
        margin = page.margin
    return PageLayout(width, height, size_mm, margin)
