"""Dense samples along polylines, each standing for a length of line, on a known segment."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

STEP = 0.1  # px: the longest piece of line one sample stands for


@dataclass
class Samples:
    """Points along a set of polylines.

    points (M, 2) px: the midpoint of every piece (segments cut into pieces of at most ``step``)
    and every vertex; weight (M,) px: the length of line each point stands for (0 at vertices,
    so ``weight.sum()`` is the total length); segment (M,): the segment each point lies on, an
    index into seg0 and seg1, (S, 2) the segments' ends (a lone point is a segment of length 0);
    step: the longest piece, so every point of a segment is within step / 2 of one of its
    samples.
    """

    points: np.ndarray
    weight: np.ndarray
    segment: np.ndarray
    seg0: np.ndarray
    seg1: np.ndarray
    step: float

    def __len__(self) -> int:
        return len(self.points)


def empty(step: float = STEP) -> Samples:
    z = np.zeros((0, 2))
    return Samples(z, np.zeros(0), np.zeros(0, np.int64), z, z, step)


def sample(polylines: list[np.ndarray], step: float = STEP) -> Samples:
    """Samples of polylines (each (N, 2) px, N >= 1) at most ``step`` px apart."""
    polylines = [p for p in polylines if len(p)]
    if not polylines:
        return empty(step)
    counts = np.array([len(p) for p in polylines])
    verts = np.concatenate(polylines).astype(np.float64)
    last = np.cumsum(counts) - 1
    starts_segment = np.ones(len(verts), bool)
    starts_segment[last] = False
    first = np.flatnonzero(starts_segment)
    lone = last[counts == 1]
    seg0 = np.concatenate([verts[first], verts[lone]])
    seg1 = np.concatenate([verts[first + 1], verts[lone]])
    # each vertex lies on the segment it starts; a last vertex on the one it ends; a lone
    # point on its own zero-length segment
    vertex_segment = np.full(len(verts), -1, np.int64)
    vertex_segment[first] = np.arange(len(first))
    ends = last[counts > 1]
    vertex_segment[ends] = vertex_segment[ends - 1]
    vertex_segment[lone] = len(first) + np.arange(len(lone))

    length = np.hypot(*(seg1 - seg0).T)
    pieces = np.maximum(1, np.ceil(length / step)).astype(np.int64)
    seg = np.repeat(np.arange(len(seg0)), pieces)
    k = np.arange(len(seg)) - np.repeat(np.cumsum(pieces) - pieces, pieces)
    t = (k + 0.5) / pieces[seg]
    mids = seg0[seg] + t[:, None] * (seg1 - seg0)[seg]
    return Samples(points=np.concatenate([mids, verts]),
                   weight=np.concatenate([(length / pieces)[seg], np.zeros(len(verts))]),
                   segment=np.concatenate([seg, vertex_segment]),
                   seg0=seg0, seg1=seg1, step=step)
