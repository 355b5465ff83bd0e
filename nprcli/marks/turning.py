"""Stylized edges by turning angle (``stroke_shape: {type: turning, angle: d, randomness: r}``).

For each edge E1 of a stroke's polyline and the next edge E2 (unit vectors), the rule of the
issue picks a shape for E1 from the dot product:

* ``E1 . E2 < -cos d`` (E2 turns back by more than 180 - d degrees): **leftward**;
* ``-cos d <= E1 . E2 <= cos d``: **straight**;
* ``E1 . E2 > cos d`` (E2 continues within d degrees of E1): **rightward**.

With probability ``randomness`` an edge's shape is instead drawn uniformly from the three
(seeded, so the same seed gives the same drawing).  The last edge of an open stroke has no next
edge and stays straight; a closed stroke's last edge uses the first as E2.

Sign convention.  The dot product is symmetric under mirroring, so it measures how *sharply*
the polyline turns, not *which way*: "left" and "right" name the side the replacement curve
bulges to, which is what needs a convention.  Image coordinates are y-down, so the screen-left
normal of a direction (dx, dy) is ``(dy, -dx)`` (for an edge heading right, (1, 0), left is
(0, -1): up on the screen).  The y-up formula ``(-dy, dx)`` would put every "left" bulge on the
screen's right; we use the y-down one, so leftward edges bulge to the left as seen on the image
of a pen travelling along the stroke, whatever the image's orientation.

Edges longer than ``max_edge`` are first cut into equal pieces (so a long straight line becomes a
row of small curves rather than one huge arc).  Shapes are geometry: a curved edge is a
quadratic Bezier arc from its start to its end whose control point sits ``2 * bulge * length``
off the edge's midpoint (so the arc's height is ``bulge * length``), sampled as a polyline (at
most 2 px chords, at least 2 per edge).  Widths and colours are interpolated along it, so PNG
(strips or outlines) and SVG (polylines or outlines; plotter mode included) draw the same curves.
"""

from __future__ import annotations

import math

import numpy as np

LEFT, STRAIGHT, RIGHT = 1, 0, -1
MAX_CHORD = 2.0  # px
MAX_SAMPLES = 32


def left_normal(d: np.ndarray) -> np.ndarray:
    """Screen-left unit normals of directions d (..., 2) in y-down image coordinates."""
    d = np.asarray(d, np.float64)
    n = np.stack([d[..., 1], -d[..., 0]], axis=-1)
    return n / np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-300)


def _is_loop(xy, closed) -> bool:
    return bool(closed and len(xy) > 3 and np.hypot(*(xy[-1] - xy[0])) <= 1e-9)


def classify(xy: np.ndarray, angle: float, closed: bool = False) -> np.ndarray:
    """(N-1,) shape of each edge of the polyline xy (N, 2): LEFT, STRAIGHT or RIGHT, from
    E1 . E2 with the next edge (see the module docstring); ``angle`` d in degrees."""
    xy = np.asarray(xy, np.float64)
    n = len(xy) - 1
    out = np.zeros(max(n, 0), np.int64)
    if n < 2 and not (_is_loop(xy, closed) and n >= 1):
        return out
    e = np.diff(xy, axis=0)
    e /= np.maximum(np.hypot(e[:, 0], e[:, 1]), 1e-300)[:, None]
    nxt = np.roll(e, -1, axis=0)  # closed loop (xy[-1] == xy[0]): the last edge's next is the first
    dot = (e * nxt).sum(axis=1)
    c = math.cos(math.radians(angle))
    out = np.where(dot < -c, LEFT, np.where(dot > c, RIGHT, STRAIGHT))
    if not _is_loop(xy, closed):
        out[-1] = STRAIGHT
    return out.astype(np.int64)


def choose(xy: np.ndarray, angle: float, randomness: float, rng: np.random.Generator | None,
           closed: bool = False) -> np.ndarray:
    """:func:`classify`, then with probability ``randomness`` a uniformly random shape per edge.
    Always draws the same number of values from ``rng`` for a given polyline."""
    shape = classify(xy, angle, closed)
    if randomness > 0 and rng is not None and len(shape):
        flip = rng.random(len(shape)) < randomness
        alt = rng.integers(-1, 2, len(shape))
        shape = np.where(flip, alt, shape)
    return shape


def shape_polyline(xy: np.ndarray, shape: np.ndarray, bulge: float, *attrs: np.ndarray):
    """Replace each edge of xy (N, 2) by its shape (LEFT / STRAIGHT / RIGHT, (N-1,)); per-point
    attributes (N,) or (N, k) are interpolated along. Returns (xy', *attrs')."""
    xy = np.asarray(xy, np.float64)
    if len(xy) < 2:
        return (xy, *attrs)
    p0, p1 = xy[:-1], xy[1:]
    e = p1 - p0
    length = np.hypot(e[:, 0], e[:, 1])
    h = bulge * length * shape  # signed height toward the left
    ctrl = 0.5 * (p0 + p1) + 2.0 * h[:, None] * left_normal(e)
    arc_len = length * (1.0 + (8.0 / 3.0) * (h / np.maximum(length, 1e-300)) ** 2)  # approx.
    k = np.where(shape != STRAIGHT, np.clip(np.ceil(arc_len / MAX_CHORD), 2, MAX_SAMPLES), 1).astype(np.int64)
    edge = np.repeat(np.arange(len(e)), k)
    start = np.cumsum(k) - k
    t = (np.arange(int(k.sum())) - start[edge]) / k[edge]
    edge = np.append(edge, len(e) - 1)
    t = np.append(t, 1.0)
    a, b, c = (1 - t) ** 2, 2 * t * (1 - t), t * t
    out = a[:, None] * p0[edge] + b[:, None] * ctrl[edge] + c[:, None] * p1[edge]
    res = [out]
    for v in attrs:
        v = np.asarray(v, np.float64)
        v0, v1 = v[:-1][edge], v[1:][edge]
        tt = t.reshape((-1,) + (1,) * (v.ndim - 1))
        res.append(v0 * (1 - tt) + v1 * tt)
    return tuple(res)


def subdivide(xy: np.ndarray, max_edge: float, *attrs: np.ndarray):
    """Cut every edge longer than ``max_edge`` px into equal pieces (attributes interpolated)."""
    xy = np.asarray(xy, np.float64)
    if len(xy) < 2:
        return (xy, *attrs)
    e = np.diff(xy, axis=0)
    k = np.maximum(np.ceil(np.hypot(e[:, 0], e[:, 1]) / max_edge), 1).astype(np.int64)
    edge = np.repeat(np.arange(len(e)), k)
    t = (np.arange(int(k.sum())) - (np.cumsum(k) - k)[edge]) / k[edge]
    edge, t = np.append(edge, len(e) - 1), np.append(t, 1.0)
    out = []
    for v in (xy, *attrs):
        v = np.asarray(v, np.float64)
        tt = t.reshape((-1,) + (1,) * (v.ndim - 1))
        out.append(v[:-1][edge] * (1 - tt) + v[1:][edge] * tt)
    return tuple(out)


def apply_turning(xy, width, color, spec, rng: np.random.Generator | None, closed: bool = False):
    """The stroke (xy, width (N,), colour (N, 3)) with its edges (after :func:`subdivide` by
    ``spec.max_edge``) shaped by ``spec`` (a :class:`nprcli.style.StrokeShape`)."""
    xy, width, color = subdivide(xy, spec.max_edge, width, color)
    shape = choose(xy, spec.angle, spec.randomness, rng, closed)
    return shape_polyline(xy, shape, spec.bulge, width, color)


def stroke_rng(spec, xy: np.ndarray, rng: np.random.Generator | None) -> np.random.Generator:
    """Random stream for one stroke's shape choice: a child of the line set's per-stroke stream
    when there is one (so ``--seed`` applies; spawning draws nothing from it), else derived from
    ``spec.seed`` and the stroke's geometry. Deterministic either way."""
    if rng is not None:
        seq = rng.bit_generator.seed_seq
        if isinstance(seq, np.random.SeedSequence):
            entropy = seq.entropy if isinstance(seq.entropy, (list, tuple)) else [seq.entropy]
            return np.random.default_rng(list(entropy) + list(seq.spawn_key) + [7919, int(spec.seed)])
    q = np.round(np.asarray(xy[[0, -1]] if len(xy) else np.zeros((1, 2)), np.float64) * 16).astype(np.int64)
    key = [int(spec.seed), len(xy)] + [int(v) & 0xFFFFFFFF for v in q.ravel()]
    return np.random.default_rng(key)
