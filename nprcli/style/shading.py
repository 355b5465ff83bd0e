"""Line-set shaders: from strokes (geometry + 3D data) to styled marks (width, colour per point).

Each modifier is a small function of a stroke's per-point data; which data a modifier needs is
declared in :func:`needed_data`, so the pipeline computes lighting or depth only when asked.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from nprcli.camera import Camera
from nprcli.style.schema import LineSet, Style, color_rgb
from nprcli.visibility.strokes import Stroke

GREY_LEVELS = 64  # colour varying along a stroke is split into pieces of these many greys


@dataclass
class Mark:
    """A styled stroke. xy: (N, 2) px; width: (N,) px; color: (3,) in 0..1; alpha in 0..1."""

    xy: np.ndarray
    width: np.ndarray
    color: tuple
    alpha: float
    closed: bool
    cap: str
    kind: str
    qi: int
    texture: object = None  # a style.StrokeTexture: PNG maps it on the strip, SVG a width profile
    join: str = "round"


@dataclass
class Layer:
    """One SVG layer (a line set, or a pen in plotter mode)."""

    index: int
    name: str
    marks: list[Mark] = field(default_factory=list)
    plotter: bool = False


def selects(ls: LineSet, s: Stroke) -> bool:
    if s.kind not in ls.select.types:
        return False
    if ls.select.objects or ls.select.materials:
        from nprcli.mesh.labels import matches
        if ls.select.objects and not (matches(tuple(ls.select.objects), s.object_name)
                                      or matches(tuple(ls.select.objects), s.group)):
            return False
        if ls.select.materials and not matches(tuple(ls.select.materials), s.material):
            return False
    if ls.select.qi is not None:
        return ls.select.qi[0] <= s.qi <= ls.select.qi[1]
    v = ls.select.visibility
    return v == "all" or (v == "visible") == (s.qi == 0)


def needed_data(style: Style) -> set[str]:
    """Which optional per-point data any line set uses: 'lighting', 'depth', 'random', 'hidden'."""
    need = set()
    for ls in style.line_sets:
        if ls.lighting is not None:
            need.add("lighting")
        if ls.distance is not None:
            need.add("depth")
        if ls.jitter is not None and (ls.jitter.amplitude > 0 or ls.jitter.thickness > 0
                                      or ls.jitter.overdraw > 1):
            need.add("random")
        if ls.select.visibility != "visible" or (ls.select.qi is not None and ls.select.qi[1] > 0):
            need.add("hidden")
    return need


def arc_length(xy: np.ndarray) -> np.ndarray:
    """(N,) cumulative length along the polyline, starting at 0."""
    if len(xy) < 2:
        return np.zeros(len(xy))
    return np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])


def simplify(xy: np.ndarray, tol: float) -> np.ndarray:
    """Indices kept by Ramer–Douglas–Peucker with tolerance ``tol`` px (ends always kept)."""
    n = len(xy)
    if n < 3 or tol <= 0:
        return np.arange(n)
    keep = np.zeros(n, bool)
    keep[[0, -1]] = True
    stack = [(0, n - 1)]
    while stack:
        a, b = stack.pop()
        if b - a < 2:
            continue
        seg = xy[b] - xy[a]
        length = np.hypot(*seg)
        rel = xy[a + 1:b] - xy[a]
        if length > 0:
            d = np.abs(seg[0] * rel[:, 1] - seg[1] * rel[:, 0]) / length
        else:
            d = np.hypot(rel[:, 0], rel[:, 1])
        k = int(np.argmax(d))
        if d[k] > tol:
            m = a + 1 + k
            keep[m] = True
            stack += [(a, m), (m, b)]
    return np.flatnonzero(keep)


def value_noise(s: np.ndarray, wavelength: float, rng: np.random.Generator) -> np.ndarray:
    """Smooth noise in [-1, 1] along arc length s (N,), knots every ``wavelength`` px."""
    n_knots = int(np.ceil((s[-1] if len(s) else 0) / wavelength)) + 2
    knots = rng.uniform(-1.0, 1.0, n_knots)
    x = s / wavelength
    i = np.floor(x).astype(np.int64)
    f = x - i
    w = f * f * (3 - 2 * f)
    return knots[i] * (1 - w) + knots[i + 1] * w


def pressure_factor(ls: LineSet, u: np.ndarray) -> np.ndarray:
    p = ls.pressure
    if p.shape == "linear":
        return 1.0 - (1.0 - p.min) * u
    if p.shape == "taper":
        return p.min + (1.0 - p.min) * np.sin(np.pi * np.clip(u, 0, 1)) ** 0.5
    pts = np.asarray(p.points, np.float64)
    return np.interp(u, pts[:, 0], pts[:, 1])


def point_attributes(ls: LineSet, s: Stroke, idx: np.ndarray, xy: np.ndarray, camera: Camera,
                     depth_range, stats=None) -> tuple[np.ndarray, np.ndarray]:
    """Width (N,) px and colour (N, 3) at the stroke points ``idx`` (xy = s.xy[idx]), before
    jitter and dashes: pressure, distance and lighting modifiers combined."""
    s_len = arc_length(xy)
    total = s_len[-1] if len(s_len) else 0.0
    u = s_len / total if total > 0 else np.zeros(len(xy))
    width = np.full(len(xy), ls.thickness, np.float64)
    base = np.array(color_rgb(ls.color)) if ls.brightness is None else np.full(3, ls.brightness)
    bright_add = np.zeros(len(xy))
    if ls.pressure is not None:
        width *= pressure_factor(ls, u)
    stats = stats or _NO_STATS
    if ls.distance is not None:
        stats.count("depth_evaluations", len(idx))
        d = ls.distance
        near = d.near if d.near is not None else depth_range[0]
        far = d.far if d.far is not None else depth_range[1]
        f = np.clip((s.depth[idx] - near) / max(far - near, 1e-12), 0.0, 1.0)
        width *= d.thickness[0] + f * (d.thickness[1] - d.thickness[0])
        bright_add += d.brightness[0] + f * (d.brightness[1] - d.brightness[0])
    if ls.lighting is not None:
        stats.count("lighting_evaluations", len(idx))
        lg = ls.lighting
        light = camera.camera_to_world_direction(lg.direction)
        light /= np.linalg.norm(light)
        n = s.normal[idx]
        nl = np.clip((n @ light) / np.maximum(np.linalg.norm(n, axis=1), 1e-300), 0.0, 1.0)
        value = lg.unlit + nl * (lg.lit - lg.unlit)
        if lg.mode in ("thickness", "both"):
            width *= value
        if lg.mode in ("brightness", "both"):
            bright_add += np.clip(value, 0.0, 1.0)
    color = np.clip(base + (1.0 - base) * np.clip(bright_add, 0.0, 1.0)[:, None], 0.0, 1.0)
    return width, color


class _NoStats:
    def count(self, name, value):
        pass


_NO_STATS = _NoStats()


def shade_stroke(ls: LineSet, s: Stroke, camera: Camera, depth_range, rng, stats=None) -> list[Mark]:
    """Apply one line set's modifiers to one stroke; returns its marks (several with dashes)."""
    idx = simplify(s.xy, ls.simplify)
    xy = s.xy[idx]
    s_len = arc_length(xy)
    if len(xy) < 2 or s_len[-1] < ls.min_length:
        return []
    width, color = point_attributes(ls, s, idx, xy, camera, depth_range, stats)
    if ls.stroke_shape is not None:  # stylized edges by turning angle: curves replace edges
        from nprcli.marks.turning import apply_turning, stroke_rng
        xy, width, color = apply_turning(xy, width, color, ls.stroke_shape,
                                         stroke_rng(ls.stroke_shape, xy, rng), s.closed)
        s_len = arc_length(xy)
    copies = 1
    jit = ls.jitter
    if rng is not None and jit is not None:
        copies = jit.overdraw
    marks = []
    for _ in range(copies):
        w, p = width, xy
        if rng is not None and jit is not None:
            if jit.thickness > 0:
                w = width * np.clip(1.0 + jit.thickness * value_noise(s_len, jit.wavelength, rng), 0.0, None)
            if jit.amplitude > 0:
                p = _displace(xy, s_len, jit, rng)
                if copies > 1 and not s.closed:  # overdrawn copies over- and undershoot the ends
                    p = _overshoot(p, 2.0 * jit.amplitude, rng)
        pieces = [(p, w, color)]
        if ls.dash is not None:
            pieces = dash_pieces(p, w, color, ls.dash.dash, ls.dash.gap)
        for pp, ww, cc in pieces:
            marks += _split_by_color(pp, ww, cc, ls, s, closed=s.closed and ls.dash is None and len(pieces) == 1)
    if ls.texture is not None:
        for m in marks:
            m.texture, m.join = ls.texture, ls.join
    return marks


def _overshoot(xy: np.ndarray, reach: float, rng) -> np.ndarray:
    """Move the two end points along the stroke by up to ``reach`` px (out or in)."""
    out = xy.copy()
    for end, nxt in ((0, 1), (-1, -2)):
        t = xy[end] - xy[nxt]
        n = float(np.hypot(*t))
        if n > 0:
            out[end] = xy[end] + t / n * rng.uniform(-0.5, 1.0) * reach
    return out


def _displace(xy, s_len, jit, rng) -> np.ndarray:
    """Offset each point along the stroke normal by smooth noise (amplitude px)."""
    tangent = np.gradient(xy, axis=0) if len(xy) > 1 else np.zeros_like(xy)
    length = np.hypot(tangent[:, 0], tangent[:, 1])
    normal = np.stack([-tangent[:, 1], tangent[:, 0]], axis=1) / np.maximum(length, 1e-12)[:, None]
    offset = jit.amplitude * value_noise(s_len, jit.wavelength, rng)
    drift = jit.amplitude * 0.5 * rng.uniform(-1, 1, 2)  # whole-stroke shift: overdrawn copies differ
    return xy + normal * offset[:, None] + drift


def _split_by_color(xy, width, color, ls: LineSet, s: Stroke, closed: bool) -> list[Mark]:
    """One mark per run of points whose quantized colour agrees (SVG strokes have one colour)."""
    q = np.round(color * (GREY_LEVELS - 1)) / (GREY_LEVELS - 1)
    if len(q) < 2 or (q == q[0]).all():
        return [Mark(xy, width, tuple(q[0]), ls.alpha, closed, ls.cap, s.kind, s.qi)]
    # colour of each piece = colour at its start point; cut where it changes
    change = np.flatnonzero(np.any(q[1:-1] != q[:-2], axis=1)) + 1
    bounds = np.concatenate([[0], change, [len(xy) - 1]])
    return [Mark(xy[a:b + 1], width[a:b + 1], tuple(q[a]), ls.alpha, False, ls.cap, s.kind, s.qi)
            for a, b in zip(bounds[:-1], bounds[1:]) if b > a]


def dash_pieces(xy, width, color, dash: float, gap: float):
    """Cut a polyline into dashes by arc length; dashes are real geometry."""
    s = arc_length(xy)
    total = s[-1]
    period = dash + gap
    out = []
    start = 0.0
    while start < total:
        end = min(start + dash, total)
        inner = np.flatnonzero((s > start) & (s < end))
        ss = np.concatenate([[start], s[inner], [end]])
        out.append((np.stack([np.interp(ss, s, xy[:, 0]), np.interp(ss, s, xy[:, 1])], axis=1),
                    np.interp(ss, s, width),
                    np.stack([np.interp(ss, s, color[:, k]) for k in range(3)], axis=1)))
        start += period
    return out


def depth_range(strokes: list[Stroke]) -> tuple[float, float]:
    if not strokes:
        return (0.0, 1.0)
    d = np.concatenate([s.depth for s in strokes])
    return float(d.min()), float(d.max())


def drawn_depth_range(style: Style, strokes: list[Stroke]) -> tuple[float, float]:
    """Depth range of the strokes some line set draws: what distance modifiers span, the same
    whether or not hidden strokes were traced for another output (a JSON)."""
    return depth_range([s for s in strokes if any(selects(ls, s) for ls in style.line_sets)])


def stream_ids(strokes: list[Stroke]) -> np.ndarray:
    """(S,) the random stream of each stroke: its rank among the visible strokes, hidden ones
    after them, so tracing hidden strokes for another output moves no visible stroke's jitter."""
    visible = np.array([s.qi == 0 for s in strokes], bool)
    ids = np.empty(len(strokes), np.int64)
    ids[visible] = np.arange(int(visible.sum()))
    ids[~visible] = int(visible.sum()) + np.arange(int((~visible).sum()))
    return ids


def build_layers(style: Style, strokes: list[Stroke], camera: Camera, seed: int,
                 plotter: bool, stats=None) -> list[Layer]:
    """Run every line set over the strokes. In plotter mode line sets with the same pen share a
    layer (style.plotting then makes it what the pen draws)."""
    drange = drawn_depth_range(style, strokes)
    streams = stream_ids(strokes)
    layers: dict[object, Layer] = {}
    for li, ls in enumerate(style.line_sets):
        key = ls.pen if plotter else li
        if key not in layers:
            name = f"pen {ls.pen}" if plotter else ls.name
            layers[key] = Layer(len(layers) + 1, name, plotter=plotter)
        layer = layers[key]
        for si, s in enumerate(strokes):
            if not selects(ls, s):
                continue
            rng = None
            if ls.jitter is not None:
                rng = np.random.default_rng([seed, li, int(streams[si])])
                if stats is not None:
                    stats.count("random_streams", 1)
            layer.marks += shade_stroke(ls, s, camera, drange, rng, stats)
    return list(layers.values())
