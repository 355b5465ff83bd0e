"""Plotter mode: every mark as what one pen of ``plotter.pen_width`` draws.

A wide stroke becomes parallel pen passes (offset polylines following its width profile), a
flat-colour fill region a hatch whose spacing follows its darkness, and strokes whose ends lie
within ``plotter.tolerance`` are joined into one pen-down path (as vpype's ``linemerge`` would)
before the paths are ordered to keep pen-up travel short. Dashes stay geometry: each dash is
a path of its own. All lengths here are pixels.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from nprcli.fills.geometry import FillOutput, Region
from nprcli.style.shading import Layer, Mark

RIM = 0.25          # another pass pair only where the uncovered rim exceeds this many pen widths
STEP = 0.8          # passes this many pen widths apart: they overlap, so no paper shows between
MIN_DARKNESS = 0.05  # regions lighter than this are not hatched (paper)
HATCH_ANGLE = 45.0  # degrees, hatch lines of fill regions


# ------------------------------------------------------------------ passes ---

def offset_normals(xy: np.ndarray, closed: bool) -> np.ndarray:
    """(N, 2) left normals of the polyline xy (N, 2), scaled at corners so an offset by d keeps
    distance d from both neighbouring segments (miter, at most 2x). ``closed``: xy[-1] == xy[0]."""
    pts = xy[:-1] if closed else xy
    d = np.diff(np.vstack([pts, pts[:1]]) if closed else pts, axis=0)
    length = np.hypot(d[:, 0], d[:, 1])
    seg = np.stack([-d[:, 1], d[:, 0]], axis=1) / np.maximum(length, 1e-12)[:, None]
    if closed:
        before, after = np.roll(seg, 1, axis=0), seg
    else:
        before = np.vstack([seg[:1], seg])
        after = np.vstack([seg, seg[-1:]])
    m = before + after
    norm = np.hypot(m[:, 0], m[:, 1])
    unit = np.where(norm[:, None] > 1e-9, m / np.maximum(norm, 1e-12)[:, None], after)
    scale = 1.0 / np.maximum(0.5 * norm, 0.5)   # 1 / cos(half the turning angle), capped at 2
    n = unit * np.where(norm > 1e-9, scale, 1.0)[:, None]
    return np.vstack([n, n[:1]]) if closed else n


def _runs(active: np.ndarray) -> list[tuple[int, int]]:
    """Half-open index ranges of the True runs of ``active`` (N,), each widened by one point
    on either side so a pass starts next to the pass inside it."""
    edges = np.diff(np.concatenate([[0], active.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return [(max(a - 1, 0), min(b + 1, len(active))) for a, b in zip(starts, ends)]


def _dedupe(m: Mark) -> tuple[np.ndarray, np.ndarray]:
    """The mark's points (K, 2) and widths (K,) without repeated consecutive points."""
    keep = np.concatenate([[True], np.hypot(*np.diff(m.xy, axis=0).T) > 1e-9])
    if m.closed:
        keep[-1] = True   # the repeated first point closes the loop
    return m.xy[keep], np.asarray(m.width, np.float64)[keep]


def pen_passes(m: Mark, pen: float) -> list[Mark]:
    """The pen paths that draw ``m``: its centre line, and where it is wider than the pen,
    pairs of passes offset to either side, STEP pen widths apart, the outermost following the
    mark's edge (offset (width - pen) / 2). Every returned mark has width ``pen``."""
    xy, w = _dedupe(m)
    if len(xy) < 2 or float(w.max()) <= 0:
        return []
    out = [_pen_mark(m, xy, pen, m.closed)]
    half = 0.5 * (w - pen)
    if float(half.max()) <= RIM * pen:
        return out
    normals = offset_normals(xy, m.closed)
    j, step = 1, STEP * pen
    while True:
        active = half > (j - 1) * step + RIM * pen
        if not active.any():
            return out
        d = np.minimum(j * step, half)
        for sign in (1.0, -1.0):
            pts = xy + sign * d[:, None] * normals
            if m.closed and active.all():
                out.append(_pen_mark(m, pts, pen, True))
                continue
            out += [_pen_mark(m, pts[a:b], pen, False) for a, b in _runs(active) if b - a >= 2]
        j += 1


def _pen_mark(m: Mark, xy: np.ndarray, pen: float, closed: bool) -> Mark:
    return Mark(xy, np.full(len(xy), pen), m.color, m.alpha, closed, m.cap, m.kind, m.qi)


# ----------------------------------------------------------------- hatching ---

def luminance(color) -> float:
    r, g, b = color
    return 0.299 * r + 0.587 * g + 0.114 * b


def hatch_lines(polygons: list[np.ndarray], spacing: float, inset: float,
                angle: float = HATCH_ANGLE) -> list[np.ndarray]:
    """Parallel segments (2, 2) filling the even-odd area of ``polygons`` (closed loops (K, 2),
    last point not repeated), ``spacing`` px apart at ``angle`` degrees, each shortened by
    ``inset`` at both ends. Lines lie on a grid fixed to the page (v = (k + 1/2) spacing)."""
    c, s = np.cos(np.radians(angle)), np.sin(np.radians(angle))
    rot = np.array([[c, -s], [s, c]])          # page -> (u along the hatch, v across it)
    loops = [np.asarray(p, np.float64) for p in polygons if len(p) >= 3]
    if not loops:
        return []
    starts = np.vstack(loops) @ rot
    ends = np.vstack([np.roll(p, -1, axis=0) for p in loops]) @ rot
    v = np.arange(np.floor(starts[:, 1].min() / spacing), np.ceil(starts[:, 1].max() / spacing) + 1)
    v = (v + 0.5) * spacing
    v0, v1 = starts[:, 1][:, None], ends[:, 1][:, None]
    cross = (v0 <= v) != (v1 <= v)             # (E, L): edge e crosses scan line l (half-open)
    t = (v - v0) / np.where(v1 == v0, 1.0, v1 - v0)
    u = starts[:, 0][:, None] + t * (ends[:, 0] - starts[:, 0])[:, None]
    out = []
    for li in range(len(v)):
        xs = np.sort(u[cross[:, li], li])
        for ua, ub in zip(xs[0::2], xs[1::2]):
            if ub - ua > 2 * inset:
                seg = np.array([[ua + inset, v[li]], [ub - inset, v[li]]])
                out.append(seg @ rot.T)
    return out


def hatch_region(region: Region, pen: float) -> list[Mark]:
    """A flat-colour region as pen lines: a hatch spaced pen / darkness (darkness = 1 -
    luminance; at least STEP pens, so black is solid), none on regions near white."""
    dark = 1.0 - luminance(region.color)
    if dark < MIN_DARKNESS:
        return []
    segs = hatch_lines(region.polygons, max(pen / dark, STEP * pen), 0.5 * pen)
    return [Mark(seg, np.full(2, pen), tuple(region.color), 1.0, False, "round", "fill", 0) for seg in segs]


def plotter_fills(fills: FillOutput, pen: float) -> FillOutput:
    """The fills as a pen draws them: the fill layer's regions hatched and its marks kept, in a
    layer of their own under the other fill layers; no raster (the PNG shows the plot)."""
    marks: list[Mark] = []
    for item in fills.underlay:
        marks += hatch_region(item, pen) if isinstance(item, Region) else [item.mark]
    for layer in fills.layers:
        layer.plotter = True
    layers = ([Layer(0, "fills", marks, plotter=True)] if marks else []) + list(fills.layers)
    return FillOutput(raster=None, underlay=[], layers=layers)


# ---------------------------------------------------------------- merging ---

class EndIndex:
    """Points (M, 2) (the ends of marks: id 2k is mark k's start, 2k + 1 its end) in a grid of
    ``cell`` px, from which ids are removed as marks are used: the nearest remaining point."""

    def __init__(self, points: np.ndarray, cell: float, ids=None):
        self.points = np.asarray(points, np.float64).reshape(-1, 2)
        self.cell = max(float(cell), 1e-9)
        self.cells: dict[tuple[int, int], set[int]] = {}
        keys = np.floor(self.points / self.cell).astype(np.int64)
        for e in (range(len(self.points)) if ids is None else ids):
            self.cells.setdefault((int(keys[e, 0]), int(keys[e, 1])), set()).add(int(e))
        self.keys = keys
        self.xs, self.ys = self.points[:, 0].tolist(), self.points[:, 1].tolist()
        self.left = sum(len(c) for c in self.cells.values())
        k = keys if len(keys) else np.zeros((1, 2), np.int64)
        self.lo, self.hi = k.min(0), k.max(0)

    def remove(self, e: int) -> None:
        cell = self.cells.get((int(self.keys[e, 0]), int(self.keys[e, 1])))
        if cell is not None and e in cell:
            cell.discard(e)
            self.left -= 1

    def nearest(self, p: np.ndarray, max_dist: float = np.inf) -> int | None:
        """The id of the remaining point nearest ``p`` (within ``max_dist``; ties: lowest id)."""
        if self.left == 0:
            return None
        px, py = float(p[0]), float(p[1])
        cx, cy = math.floor(px / self.cell), math.floor(py / self.cell)
        xs, ys, cells = self.xs, self.ys, self.cells
        reach = int(max(abs(cx - self.lo[0]), abs(cx - self.hi[0]), abs(cy - self.lo[1]), abs(cy - self.hi[1])))
        best, best_d = None, max_dist
        for r in range(reach + 1):
            if (r - 1) * self.cell > best_d:
                break
            for key in _ring(cx, cy, r):
                for e in cells.get(key, ()):
                    d = math.hypot(xs[e] - px, ys[e] - py)
                    if d < best_d or (d == best_d and best is not None and e < best):
                        best, best_d = e, d
        return best


def _ring(cx: int, cy: int, r: int):
    """The grid cells at Chebyshev distance r from (cx, cy)."""
    if r == 0:
        yield cx, cy
        return
    for dx in range(-r, r + 1):
        yield cx + dx, cy - r
        yield cx + dx, cy + r
    for dy in range(-r + 1, r):
        yield cx - r, cy + dy
        yield cx + r, cy + dy


def _ends(marks: list[Mark]) -> np.ndarray:
    """(2 * len(marks), 2): each mark's start and end."""
    return np.array([m.xy[k] for m in marks for k in (0, -1)], np.float64).reshape(-1, 2)


def near_ends(points: np.ndarray, owner: np.ndarray, tol: float) -> dict[int, list[int]]:
    """For each point (M, 2) the other points within ``tol`` that belong to another owner (M,),
    nearest first (ties: lowest id); points with none are left out. Vectorized over a grid of
    ``tol`` cells: only the 3 x 3 cells around a point can hold its neighbours."""
    keys = np.floor(points / tol).astype(np.int64)
    keys -= keys.min(axis=0) - 1
    width = int(keys[:, 1].max()) + 2
    flat = keys[:, 0] * width + keys[:, 1]
    order = np.argsort(flat, kind="stable")
    sorted_keys = flat[order]
    src, dst = [], []
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            q = flat + dx * width + dy
            lo, hi = np.searchsorted(sorted_keys, q, "left"), np.searchsorted(sorted_keys, q, "right")
            n = hi - lo
            if not n.any():
                continue
            a = np.repeat(np.arange(len(points)), n)
            b = order[np.repeat(lo - np.cumsum(n) + n, n) + np.arange(n.sum())]
            src.append(a)
            dst.append(b)
    if not src:
        return {}
    a, b = np.concatenate(src), np.concatenate(dst)
    d = np.hypot(*(points[a] - points[b]).T)
    keep = (owner[a] != owner[b]) & (d <= tol)
    a, b, d = a[keep], b[keep], d[keep]
    out: dict[int, list[int]] = {}
    for k in np.lexsort((b, d, a)):
        out.setdefault(int(a[k]), []).append(int(b[k]))
    return out


def merge_ends(marks: list[Mark], tol: float) -> list[Mark]:
    """Join open marks whose ends lie within ``tol`` px into longer ones (reversing marks as
    needed), appending at the end and prepending at the start until nothing is near; the
    joined mark keeps the first mark's colour, cap and kind. Closed marks stay as they are."""
    is_open = np.array([not m.closed for m in marks], bool)
    ids = np.flatnonzero(np.repeat(is_open, 2))
    if len(ids) < 4:
        return list(marks)
    ends = _ends(marks)
    near = {int(ids[a]): [int(ids[b]) for b in bs]
            for a, bs in near_ends(ends[ids], ids // 2, max(float(tol), 1e-9)).items()}
    free = is_open.copy()
    out = []
    for i, m in enumerate(marks):
        if m.closed:
            out.append(m)
            continue
        if not free[i]:
            continue
        free[i] = False
        parts = [(m.xy, np.asarray(m.width, np.float64))]
        tips = [2 * i, 2 * i + 1]           # end ids at the chain's start and end
        for prepend in (False, True):
            while True:
                e = next((e for e in near.get(tips[0] if prepend else tips[1], ()) if free[e // 2]), None)
                if e is None:
                    break
                j, at_end = divmod(e, 2)
                free[j] = False
                xy, w = marks[j].xy, np.asarray(marks[j].width, np.float64)
                if at_end != prepend:   # appending to its end, or prepending its start: reverse
                    xy, w = xy[::-1], w[::-1]
                far = 2 * j + (1 - at_end)  # the end id that becomes the chain's tip
                if prepend:
                    parts.insert(0, (xy, w))
                    tips[0] = far
                else:
                    parts.append((xy, w))
                    tips[1] = far
        out.append(m if len(parts) == 1 else _joined(m, parts))
    return out


def _joined(first: Mark, parts: list[tuple[np.ndarray, np.ndarray]]) -> Mark:
    """One mark through ``parts`` (xy (K, 2), width (K,)), a point shared by two parts once."""
    xys, ws = [parts[0][0]], [parts[0][1]]
    for xy, w in parts[1:]:
        skip = 1 if np.hypot(*(xy[0] - xys[-1][-1])) <= 1e-9 else 0
        xys.append(xy[skip:])
        ws.append(w[skip:])
    return Mark(np.vstack(xys), np.concatenate(ws), first.color, first.alpha, False, first.cap, first.kind,
                first.qi)


# --------------------------------------------------------------- ordering ---

def order_for_plotter(marks: list[Mark]) -> list[Mark]:
    """Greedy nearest-neighbour order from the page origin: each next mark is the one whose
    start or end (then reversed, unless closed) is nearest the pen, so pen-up travel is short."""
    if len(marks) < 2:
        return list(marks)
    ends = _ends(marks)
    span = np.ptp(ends, axis=0)
    index = EndIndex(ends, max(float(np.sqrt(span[0] * span[1] / len(marks))), float(span.max()) / 256, 1.0))
    pos = np.zeros(2)
    out = []
    for _ in range(len(marks)):
        k, at_end = divmod(index.nearest(pos), 2)
        index.remove(2 * k)
        index.remove(2 * k + 1)
        m = marks[k]
        if at_end and not m.closed:
            m = dataclasses.replace(m, xy=m.xy[::-1].copy(), width=np.asarray(m.width)[::-1].copy())
        out.append(m)
        pos = m.xy[-1]
    return out


# ------------------------------------------------------------------ layers ---

def pen_color(marks: list[Mark]) -> tuple:
    """The ink of a pen layer: the darkest colour its marks have (lighter greys along a stroke
    are what a pen cannot draw)."""
    return min((m.color for m in marks), key=luminance)


def plot_layer(layer: Layer, pen: float, tol: float) -> Layer:
    """``layer`` as a pen draws it: one colour, strokes joined within ``tol``, wide ones as
    parallel passes, then ordered for short pen-up travel."""
    if not layer.marks:
        return layer
    ink = pen_color(layer.marks)
    marks = [dataclasses.replace(m, color=ink, alpha=1.0, texture=None) for m in layer.marks]
    passes = [p for m in merge_ends(marks, tol) for p in pen_passes(m, pen)]
    layer.marks = order_for_plotter(merge_ends(passes, tol))
    layer.plotter = True
    return layer


def pen_width_px(style) -> float:
    """The plotter pen width of ``style`` in px (``plotter.pen_width`` mm at ``page.dpi``)."""
    return style.plotter.pen_width / 25.4 * style.page.dpi


def plot_layers(style, fills: FillOutput, line_layers: list[Layer]) -> tuple[FillOutput, list[Layer]]:
    """Plotter mode: the fills as pen lines (:func:`plotter_fills`), then every layer, fill
    layers under line layers, numbered once (drawing.compose) and drawn by one pen each."""
    from nprcli.drawing import compose
    pen = pen_width_px(style)
    tol = style.plotter.tolerance / 25.4 * style.page.dpi
    fills = plotter_fills(fills, pen)
    layers = compose(fills.layers, line_layers, fills)
    return fills, [plot_layer(layer, pen, tol) for layer in layers]
