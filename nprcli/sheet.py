"""Multi-view drawing sheets: orthographic views of one model laid out by a projection
convention on a paper page, at one common scale, each view a layer, with lettering.

* Views look along the model's axes (y up, the front seen from +z): front, back, top, bottom,
  left, right, and ``iso`` (isometric, from the front-right-top corner).
* Layout (ISO 128-30): third-angle projection puts each view on the side it is seen from (the
  top above the front, the right view to its right); first-angle on the opposite side (the top
  below, the right view to the left). The back view goes beyond the side views; the isometric
  view takes a free corner of the grid. Views in one column share their x positions and views
  in one row their y, so every edge lines up from view to view.
* Scale: model units are taken as millimetres; the largest standard scale (1, 2 or 5 times a
  power of ten, as enlargement or reduction) at which the grid fits the paper inside its
  border, with room for the view names, unless one is given.
* Each view is rendered by the pipeline (an exact hidden-line drawing; the technical style
  draws hidden lines dashed) with an orthographic camera and moved into place; its marks, fill
  marks included, make one layer named after it. The names, the scale and the projection are
  single-stroke lettering (marks/lettering) in a layer of their own, with the border.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from nprcli.camera import Camera
from nprcli.drawing import Drawing, StyledStroke, compose
from nprcli.errors import NprError
from nprcli.fills.geometry import FillOutput
from nprcli.marks.lettering import text_marks
from nprcli.mesh.mesh import Mesh
from nprcli.page import PAPERS
from nprcli.style.shading import Layer, Mark

# eye direction (from the model toward the eye) and image up of each view
VIEWS = {
    "front": ((0.0, 0.0, 1.0), (0.0, 1.0, 0.0)),
    "back": ((0.0, 0.0, -1.0), (0.0, 1.0, 0.0)),
    "top": ((0.0, 1.0, 0.0), (0.0, 0.0, -1.0)),
    "bottom": ((0.0, -1.0, 0.0), (0.0, 0.0, 1.0)),
    "right": ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0)),
    "left": ((-1.0, 0.0, 0.0), (0.0, 1.0, 0.0)),
    "iso": ((1.0, 1.0, 1.0), (0.0, 1.0, 0.0)),
}
TITLES = {"iso": "isometric"}
# grid cell (column, row; rows downward) of each view, by projection
GRID = {
    "third": {"front": (0, 0), "top": (0, -1), "bottom": (0, 1), "right": (1, 0), "left": (-1, 0), "back": (2, 0)},
    "first": {"front": (0, 0), "top": (0, 1), "bottom": (0, -1), "right": (-1, 0), "left": (1, 0), "back": (-2, 0)},
}
CORNERS = ((1, -1), (-1, -1), (1, 1), (-1, 1))   # where the isometric view may go, in this order
BORDER_MM = 10.0     # page edge to the border line
GAP_MM = 14.0        # between views: room for their names
TITLE_MM = 12.0      # the strip above the bottom border with the scale and projection
LETTER_MM = 3.5      # lettering height (ISO 3098)
PAD_MM = 2.0         # around each view's image, so no line touches its edge
COVER_PX = 0.75      # a hidden mark this close to a visible line all along is not drawn


@dataclass
class SheetView:
    """One placed view: name, camera, page offset (2,) px of its image's top-left corner."""

    name: str
    camera: Camera
    offset: np.ndarray


def paper_size_mm(paper: str, landscape: bool = True) -> tuple[float, float]:
    """(width, height) mm of a named paper (nprcli.page.PAPERS: a0-a5, letter, legal, tabloid)
    or 'WxHmm'."""
    key = paper.lower().strip()
    if key in PAPERS:
        w, h = PAPERS[key]
    else:
        body = key[:-2] if key.endswith("mm") else key
        try:
            w, h = (float(v) for v in body.split("x"))
        except ValueError:
            raise NprError(f"--page: unknown paper '{paper}' (known: {', '.join(PAPERS)}, or WxHmm)") from None
        if not (w > 0 and h > 0 and math.isfinite(w) and math.isfinite(h)):
            raise NprError(f"--page: paper size must be positive, got '{paper}'")
    w, h = max(w, h), min(w, h)
    return (w, h) if landscape else (h, w)


def parse_scale(text: str) -> float:
    """'1:2' -> 0.5, '5:1' -> 5 (paper mm per model unit)."""
    try:
        a, b = (float(v) for v in text.split(":"))
    except ValueError:
        raise NprError(f"--scale: expected A:B (e.g. 1:2 or 5:1), got '{text}'") from None
    if not (a > 0 and b > 0 and math.isfinite(a / b)):
        raise NprError(f"--scale: both sides must be positive, got '{text}'")
    return a / b


def scale_text(scale: float) -> str:
    """The ratio of a scale: 0.5 -> '1:2', 10 -> '10:1'."""
    if scale >= 1:
        return f"{_round(scale):g}:1"
    return f"1:{_round(1 / scale):g}"


def _round(x: float) -> float:
    return float(f"{x:.4g}")


def standard_scale(fit: float) -> float:
    """The largest scale 1, 2 or 5 times a power of ten not above ``fit``."""
    e = math.floor(math.log10(fit))
    for k in (5.0, 2.0, 1.0):
        if k * 10.0 ** e <= fit * (1 + 1e-12):
            return k * 10.0 ** e
    return 10.0 ** e


def view_frame(name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(direction toward the eye, image right, image up) unit vectors of a view."""
    d, up = (np.asarray(v, np.float64) for v in VIEWS[name])
    d = d / np.linalg.norm(d)
    right = np.cross(-d, up)
    right /= np.linalg.norm(right)
    return d, right, np.cross(right, -d)


def layout(names: list[str], projection: str) -> dict[str, tuple[int, int]]:
    """Grid cell of every view."""
    if projection not in GRID:
        raise NprError(f"--projection: expected first or third, got '{projection}'")
    cells: dict[str, tuple[int, int]] = {}
    for n in names:
        if n not in VIEWS:
            raise NprError(f"--views: unknown view '{n}' (known: {', '.join(VIEWS)})")
        if n in cells:
            raise NprError(f"--views: '{n}' given twice")
        if n != "iso":
            cells[n] = GRID[projection][n]
    if "iso" in names:
        taken = set(cells.values())
        free = [c for c in CORNERS if c not in taken]
        cells["iso"] = free[0] if free else (max(c for c, _ in taken) + 1, min(r for _, r in taken))
    return cells


def make_sheet(mesh: Mesh, style, views=("front", "top", "right", "iso"), projection: str = "first",
               paper: str = "a3", landscape: bool = True, scale: float | None = None, title: str = "") -> Drawing:
    """The sheet of ``mesh`` (already cut, if it is to be) in ``style`` (a Style)."""
    from nprcli.api import render

    dpi = style.page.dpi
    px_mm = dpi / 25.4
    page_w, page_h = paper_size_mm(paper, landscape)
    cells = layout(list(views), projection)
    centre = 0.5 * (mesh.bounds[0] + mesh.bounds[1])
    # each view's extent about the model centre, in model units: left, right, below, above
    ext = {}
    for n in cells:
        _, right, up = view_frame(n)
        c = mesh.vertices - centre
        u, v = c @ right, c @ up
        ext[n] = (-u.min(), u.max(), -v.min(), v.max())
    cols = sorted({c for c, _ in cells.values()})
    rows = sorted({r for _, r in cells.values()})
    left = {c: max(ext[n][0] for n, (cc, _) in cells.items() if cc == c) for c in cols}
    right_ = {c: max(ext[n][1] for n, (cc, _) in cells.items() if cc == c) for c in cols}
    below = {r: max(ext[n][2] for n, (_, rr) in cells.items() if rr == r) for r in rows}
    above = {r: max(ext[n][3] for n, (_, rr) in cells.items() if rr == r) for r in rows}
    grid_w = sum(left[c] + right_[c] for c in cols)
    grid_h = sum(below[r] + above[r] for r in rows)
    avail_w = page_w - 2 * BORDER_MM - GAP_MM * (len(cols) + 1) - 2 * PAD_MM * len(cols)
    avail_h = page_h - 2 * BORDER_MM - TITLE_MM - GAP_MM * (len(rows) + 1) - 2 * PAD_MM * len(rows)
    if avail_w <= 0 or avail_h <= 0:
        raise NprError(f"--page: {paper} is too small for {len(cols)} x {len(rows)} views")
    if scale is None:
        fit = min(avail_w / max(grid_w, 1e-12), avail_h / max(grid_h, 1e-12))
        scale = standard_scale(fit)
    unit_px = scale * px_mm                       # px per model unit
    # column and row centres on the page (px), the grid centred in the space above the title
    col_w = {c: (left[c] + right_[c]) * unit_px + 2 * PAD_MM * px_mm for c in cols}
    row_h = {r: (below[r] + above[r]) * unit_px + 2 * PAD_MM * px_mm for r in rows}
    total_w = sum(col_w.values()) + GAP_MM * px_mm * (len(cols) - 1)
    total_h = sum(row_h.values()) + GAP_MM * px_mm * (len(rows) - 1)
    width, height = int(round(page_w * px_mm)), int(round(page_h * px_mm))
    x0 = 0.5 * (width - total_w)
    y0 = BORDER_MM * px_mm + 0.5 * ((page_h - 2 * BORDER_MM - TITLE_MM) * px_mm - total_h)
    col_x, x = {}, x0
    for c in cols:
        col_x[c] = x
        x += col_w[c] + GAP_MM * px_mm
    row_y, y = {}, y0
    for r in rows:
        row_y[r] = y
        y += row_h[r] + GAP_MM * px_mm
    placed, layers, strokes, styled = [], [], [], []
    lettering = []
    letter_px, pen = LETTER_MM * px_mm, 0.35 * px_mm
    for n in views:
        c, r = cells[n]
        w_px, h_px = int(math.ceil(col_w[c])), int(math.ceil(row_h[r]))
        d, rt, up = view_frame(n)
        # the model centre sits left[c] + pad from the cell's left edge and above[r] + pad below its top
        cx = PAD_MM * px_mm + left[c] * unit_px
        cy = PAD_MM * px_mm + above[r] * unit_px
        target = centre + rt * ((0.5 * w_px - cx) / unit_px) - up * ((0.5 * h_px - cy) / unit_px)
        cam = Camera(target + d * 3.0 * mesh.diagonal, target, up, w_px, h_px, ortho=True,
                     ortho_height=h_px / unit_px)
        offset = np.array([col_x[c], row_y[r]])
        drawing = render(mesh, style, cam)
        marks = precedence([dataclasses.replace(m, xy=m.xy + offset) for layer in drawing.layers
                            for m in layer.marks])
        layers.append(Layer(0, n, marks, plotter=any(layer.plotter for layer in drawing.layers)))
        for s, row in zip(drawing.strokes, drawing.styled):
            strokes.append(dataclasses.replace(s, xy=s.xy + offset))
            styled.append([StyledStroke(f"{n}:{st.line_set}", st.width, st.color) for st in row])
        placed.append(SheetView(n, cam, offset))
        label = TITLES.get(n, n)
        lettering += text_marks(label, offset[0] + 0.5 * w_px, offset[1] + h_px + 1.6 * letter_px, letter_px, pen,
                                align="center")
    lettering += _frame(width, height, px_mm, pen)
    bottom = height - BORDER_MM * px_mm - 0.5 * (TITLE_MM * px_mm - letter_px)
    info = f"SCALE {scale_text(scale)}    {projection.upper()} ANGLE PROJECTION"
    lettering += text_marks(info, width - BORDER_MM * px_mm - 2 * letter_px, bottom, letter_px, pen, align="right")
    if title:
        lettering += text_marks(title, BORDER_MM * px_mm + 2 * letter_px, bottom, letter_px, pen)
    layers.append(Layer(0, "lettering", lettering))
    layers = compose([], layers)
    meta = {"generator": "npr sheet", "model": title, "style": style.name, "views": ",".join(views),
            "projection": projection, "scale": scale_text(scale)}
    sheet = Drawing(width, height, dpi, style.page.background, layers, strokes, styled, FillOutput(), meta,
                    placed[0].camera, None, {})
    if hasattr(sheet, "page_mm"):
        sheet.page_mm = (page_w, page_h)     # the SVG says the paper's size exactly
    return sheet


def precedence(marks: list[Mark], tol_px: float = COVER_PX) -> list[Mark]:
    """A view's marks in drawing order, fills, hidden lines, visible lines, without the hidden
    marks that lie on visible lines (ISO 128: a visible line takes precedence; an orthographic
    view of a part has the back edges of its faces right behind the front ones)."""
    fills = [m for m in marks if m.kind == "section-hatch"]
    lines = [m for m in marks if m.kind != "section-hatch"]
    visible = [m for m in lines if m.qi == 0]
    hidden = [m for m in lines if m.qi > 0]
    if hidden and visible:
        from scipy.spatial import cKDTree

        tree = cKDTree(np.concatenate([_resample(m.xy, 0.25 * tol_px) for m in visible]))
        hidden = [m for m in hidden if tree.query(_resample(m.xy, 0.5 * tol_px))[0].max() > tol_px]
    return fills + hidden + visible


def _resample(xy: np.ndarray, step: float) -> np.ndarray:
    """Points along the polyline (N, 2) at most ``step`` apart (its vertices included)."""
    if len(xy) < 2:
        return xy
    seg = np.hypot(*np.diff(xy, axis=0).T)
    n = np.maximum(np.ceil(seg / step).astype(np.int64), 1)
    k = np.repeat(np.arange(len(seg)), n)
    t = (np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n)) / n[k]
    return np.vstack([xy[k] + t[:, None] * (xy[k + 1] - xy[k]), xy[-1:]])


def _frame(width: int, height: int, px_mm: float, pen: float) -> list[Mark]:
    """The border, and the line above the title strip."""
    b = BORDER_MM * px_mm
    box = np.array([[b, b], [width - b, b], [width - b, height - b], [b, height - b], [b, b]])
    strip_y = height - b - TITLE_MM * px_mm
    strip = np.array([[b, strip_y], [width - b, strip_y]])
    return [Mark(box, np.full(5, 2 * pen), (0.0, 0.0, 0.0), 1.0, True, "butt", "frame", 0),
            Mark(strip, np.full(2, pen), (0.0, 0.0, 0.0), 1.0, False, "butt", "frame", 0)]
