"""Strokes: runs of elementary segments of one chain with equal QI, with per-point 3D data."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .features import LINE_TYPES, Segments
from .visibility import Elementary, Projected, point_on_piece


@dataclass
class Stroke:
    """One drawable line. xy: (N, 2) pixels; depth: (N,); xyz: (N, 3) world; normal: (N, 3);
    face: (N,) carrying face of each point (of the piece it ends)."""

    kind: str
    qi: int
    closed: bool
    xy: np.ndarray
    depth: np.ndarray
    xyz: np.ndarray
    normal: np.ndarray
    face: np.ndarray
    obj: int = 0

    def length(self) -> float:
        return float(np.hypot(*np.diff(self.xy, axis=0).T).sum()) if len(self.xy) > 1 else 0.0


def build_strokes(proj: Projected, seg: Segments, el: Elementary, qi: np.ndarray, ortho: bool,
                  face_object: np.ndarray, hidden: bool = True) -> list[Stroke]:
    """Merge consecutive elementary segments with equal QI into strokes; hidden ones (QI > 0)
    only when ``hidden`` is set (nothing asks for them otherwise)."""
    strokes: list[Stroke] = []
    if len(el.chain) == 0:
        return strokes
    new_run = np.concatenate([[True], (el.chain[1:] != el.chain[:-1]) | (qi[1:] != qi[:-1])])
    run_id = np.cumsum(new_run) - 1
    starts = np.flatnonzero(new_run)
    ends = np.concatenate([starts[1:], [len(el.chain)]]) - 1
    pl = proj.lines
    counts = np.diff(pl.offsets) - 1
    runs = [(int(el.chain[s]), float(el.u0[s]), float(el.u1[e]), int(qi[s])) for s, e in zip(starts, ends)]
    del run_id
    # closed chains: join the last run with the first when their QI agree
    by_chain: dict[int, list[int]] = {}
    for k, r in enumerate(runs):
        by_chain.setdefault(r[0], []).append(k)
    for c, ks in by_chain.items():
        full = counts[c]
        if pl.closed[c]:
            if len(ks) == 1:
                if runs[ks[0]][3] > 0 and not hidden:
                    continue
                strokes.append(_make(proj, seg, c, [(0.0, float(full))], runs[ks[0]][3], True, ortho, face_object))
                continue
            first, last = runs[ks[0]], runs[ks[-1]]
            if first[3] == last[3] and (first[3] == 0 or hidden):
                spans = [(last[1], float(full)), (0.0, first[2])]
                strokes.append(_make(proj, seg, c, spans, first[3], False, ortho, face_object))
                ks = ks[1:-1]
        for k in ks:
            _, u0, u1, q = runs[k]
            if q > 0 and not hidden:
                continue
            strokes.append(_make(proj, seg, c, [(u0, u1)], q, False, ortho, face_object))
    return strokes


def _make(proj: Projected, seg: Segments, chain: int, spans, qi: int, closed: bool, ortho: bool,
          face_object) -> Stroke:
    """Points of chain parameter spans [(u0, u1), ...] joined end to start."""
    pl = proj.lines
    base = pl.offsets[chain]
    pbase = pl.piece_offsets()[chain]
    count = pl.offsets[chain + 1] - base - 1
    pieces, ts = [], []
    for k, (u0, u1) in enumerate(spans):
        inner = np.arange(int(np.floor(u0)) + 1, int(np.ceil(u1)))
        inner = inner[(inner > u0 + 1e-12) & (inner < u1 - 1e-12)]
        us = np.concatenate([[u0], inner.astype(np.float64), [u1]])
        if k > 0:
            us = us[1:]  # the wrap point is shared
        loc = np.minimum(np.floor(us).astype(np.int64), count - 1)
        pieces.append(loc)
        ts.append(us - loc)
    loc = np.concatenate(pieces)
    t = np.concatenate(ts)
    piece = pbase + loc
    start = base + loc
    xy = proj.xy[start] + t[:, None] * (proj.xy[start + 1] - proj.xy[start])
    xyz, normal, depth = point_on_piece(proj, piece, t, ortho)
    face = seg.face[pl.piece_seg[piece]]
    if closed:  # repeat the first point exactly
        xy[-1], xyz[-1], normal[-1], depth[-1] = xy[0], xyz[0], normal[0], depth[0]
    return Stroke(LINE_TYPES[pl.kind[chain]], int(qi), closed, xy, depth, xyz, normal, face,
                  int(face_object[face[0]]) if len(face) else 0)
