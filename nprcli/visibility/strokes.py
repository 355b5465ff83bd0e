"""Strokes: runs of elementary segments of one chain with equal QI, with per-point 3D data."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nprcli.lines.features import LINE_TYPES, Segments
from nprcli.visibility.elementary import Elementary, Projected, point_on_piece


@dataclass
class Stroke:
    """One drawable line. xy: (N, 2) pixels; depth: (N,); xyz: (N, 3) world; normal: (N, 3);
    face: (N,) carrying face of each point (of the piece it ends); obj: its object; object_name,
    material, group: the names line sets select by (mesh/labels; '' = none); parts: for a
    stroke joined from several line types (visibility/stroke_joins), ((first point, type), ...)
    where each type starts, else empty."""

    kind: str
    qi: int
    closed: bool
    xy: np.ndarray
    depth: np.ndarray
    xyz: np.ndarray
    normal: np.ndarray
    face: np.ndarray
    obj: int = 0
    object_name: str = ""
    material: str = ""
    group: str = ""
    parts: tuple = ()

    def length(self) -> float:
        return float(np.hypot(*np.diff(self.xy, axis=0).T).sum()) if len(self.xy) > 1 else 0.0


def build_strokes(proj: Projected, seg: Segments, el: Elementary, qi: np.ndarray, ortho: bool,
                  face_object: np.ndarray, hidden: bool = True) -> list[Stroke]:
    """Merge consecutive elementary segments with equal QI into strokes; hidden ones (QI > 0)
    only when ``hidden`` is set (nothing asks for them otherwise)."""
    strokes: list[Stroke] = []
    if len(el.chain) == 0:
        return strokes
    qi = absorb_specks(proj, el, qi)
    new_run = np.concatenate([[True], (el.chain[1:] != el.chain[:-1]) | (qi[1:] != qi[:-1])])
    starts = np.flatnonzero(new_run)
    ends = np.concatenate([starts[1:], [len(el.chain)]]) - 1
    pl = proj.lines
    counts = np.diff(pl.offsets) - 1
    runs = [(int(el.chain[s]), float(el.u0[s]), float(el.u1[e]), int(qi[s])) for s, e in zip(starts, ends)]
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


SPECK_PX = 1.0  # runs of equal QI shorter than this in the image take their neighbours' QI


def image_lengths(proj: Projected, el: Elementary) -> np.ndarray:
    """(E,) image-space length in pixels of every elementary segment (along its chain)."""
    pl = proj.lines
    start, _, _ = proj.piece_arrays()
    plen = np.hypot(*(proj.xy[start + 1] - proj.xy[start]).T)
    po = pl.piece_offsets()
    cum = np.concatenate([[0.0], np.cumsum(plen)])
    counts = np.diff(pl.offsets) - 1

    def arc(u):
        loc = np.clip(np.floor(u).astype(np.int64), 0, np.maximum(counts[el.chain] - 1, 0))
        piece = po[el.chain] + loc
        return cum[piece] + (u - loc) * plen[np.minimum(piece, len(plen) - 1)]

    return np.maximum(arc(el.u1) - arc(el.u0), 0.0)


def absorb_specks(proj: Projected, el: Elementary, qi: np.ndarray) -> np.ndarray:
    """(E,) QI where every run of equal QI shorter than SPECK_PX takes its neighbours' QI when
    they agree (a sub-pixel glimpse between hidden parts, or a sub-pixel gap in a visible line,
    which no pen can draw and which would split a stroke in two), and the QI of its one
    neighbour at a chain end (a stub past a corner). Closed chains wrap around."""
    n = len(qi)
    if n < 2:
        return qi
    new_run = np.concatenate([[True], (el.chain[1:] != el.chain[:-1]) | (qi[1:] != qi[:-1])])
    run = np.cumsum(new_run) - 1
    r_start = np.flatnonzero(new_run)
    r_chain, r_qi = el.chain[r_start], qi[r_start]
    r_len = np.bincount(run, weights=image_lengths(proj, el))
    nr = len(r_start)
    first = np.concatenate([[True], r_chain[1:] != r_chain[:-1]])
    last = np.concatenate([r_chain[1:] != r_chain[:-1], [True]])
    closed = proj.lines.closed[r_chain]
    idx = np.arange(nr)
    # neighbours within the chain (closed chains wrap): -1 where there is none
    chain_first = np.maximum.accumulate(np.where(first, idx, 0))
    chain_last = np.flatnonzero(last)[np.cumsum(first) - 1]
    prev = np.where(first, np.where(closed, chain_last, -1), idx - 1)
    nxt = np.where(last, np.where(closed, chain_first, -1), idx + 1)
    prev = np.where(prev == idx, -1, prev)
    nxt = np.where(nxt == idx, -1, nxt)
    q_prev = np.where(prev >= 0, r_qi[np.maximum(prev, 0)], -1)
    q_next = np.where(nxt >= 0, r_qi[np.maximum(nxt, 0)], -1)
    small = r_len < SPECK_PX
    inner = small & (prev >= 0) & (nxt >= 0)
    both = inner & (q_prev == q_next)
    # a glimpse between two hidden runs is hidden whatever their QI (the same drawing whether
    # QI is capped at 1 or counted in full)
    glimpse = inner & (r_qi == 0) & (q_prev > 0) & (q_next > 0)
    one = small & ((prev < 0) ^ (nxt < 0))
    out_qi = r_qi.copy()
    out_qi[glimpse] = np.minimum(q_prev, q_next)[glimpse]
    out_qi[both] = q_prev[both]
    out_qi[one] = np.maximum(q_prev, q_next)[one]
    return out_qi[run].astype(qi.dtype)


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
