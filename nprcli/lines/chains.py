"""Chaining segments into polylines, and clipping polylines against the view volume.

A :class:`Polylines` holds C chains in one structure of arrays: chain c owns points
``offsets[c]:offsets[c+1]`` and the pieces (segments) between consecutive points; a closed chain
repeats its first point at the end. Each piece remembers the :class:`Segments` row it came from.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nprcli import jit
from nprcli.lines.features import Segments


@dataclass
class Polylines:
    """points: (N, 3) world; normals: (N, 3); offsets: (C+1,) into points;
    piece_seg: (N - C,) Segments row of each piece (pieces of chain c start at offsets[c] - c);
    closed: (C,) bool; kind: (C,) int8."""

    points: np.ndarray
    normals: np.ndarray
    offsets: np.ndarray
    piece_seg: np.ndarray
    closed: np.ndarray
    kind: np.ndarray

    def __len__(self) -> int:
        return len(self.closed)

    def piece_offsets(self) -> np.ndarray:
        """(C+1,) offsets into the pieces arrays."""
        return self.offsets - np.arange(len(self.offsets))


CHAIN_JIT_SEGMENTS = 20_000  # from here the chains are walked by the compiled kernel

def edge_chains(edges: np.ndarray) -> np.ndarray:
    """(K,) chain label of each edge (K, 2): edges joined through vertices shared by exactly two
    of them (a junction of three or more ends every chain there). Vectorized hook-and-jump."""
    k = len(edges)
    flat = edges.reshape(-1)
    order = np.argsort(flat, kind="stable")
    sv = flat[order]
    new = np.concatenate([[True], sv[1:] != sv[:-1]])
    gid = np.cumsum(new) - 1
    counts = np.bincount(gid)
    starts = np.flatnonzero(new & (counts[gid] == 2))
    a, b = order[starts] // 2, order[starts + 1] // 2
    label = np.arange(k)
    while len(a):
        m = np.minimum(label[a], label[b])
        new_label = label.copy()
        np.minimum.at(new_label, label[a], m)
        np.minimum.at(new_label, label[b], m)
        new_label = new_label[new_label]
        new_label = new_label[new_label]
        if np.array_equal(new_label, label):
            break
        label = new_label
    _, dense = np.unique(label, return_inverse=True)
    return dense.reshape(-1)


def chain_segments(seg: Segments) -> Polylines:
    """Join segments that share an endpoint key into maximal chains.

    A key shared by exactly two segment ends links them; keys with one or more than two ends
    (boundary ends, junctions) end chains. Chains never mix line types.
    """
    n = len(seg)
    if n == 0:
        return Polylines(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(1, np.int64),
                         np.zeros(0, np.int64), np.zeros(0, bool), np.zeros(0, np.int8))
    keys = (seg.keys + (seg.kind.astype(np.int64) << 48)[:, None]).reshape(-1)
    order = np.argsort(keys, kind="stable")
    sk = keys[order]
    new_group = np.concatenate([[True], sk[1:] != sk[:-1]])
    gid = np.cumsum(new_group) - 1
    counts = np.bincount(gid)
    partner = np.full(2 * n, -1, np.int64)
    pair_start = np.flatnonzero(new_group & (counts[gid] == 2))
    a, b = order[pair_start], order[pair_start + 1]
    same_seg = (a // 2) == (b // 2)
    a, b = a[~same_seg], b[~same_seg]
    partner[a], partner[b] = b, a
    ja, jb = _junction_pairs(seg, order, gid, counts, new_group)
    partner[ja], partner[jb] = jb, ja

    k = jit.kernels("chains", n, minimum=CHAIN_JIT_SEGMENTS)
    if k is not None:
        seg_order, flip, lengths, closed = k.walk_chains(partner, n)
    else:
        seg_order, flip, lengths, closed = _walk(partner, n)
    seg_order, flip = _canonical_loop_starts(seg, seg_order, flip, lengths, closed)
    p0 = np.where(flip[:, None], seg.p[seg_order, 1], seg.p[seg_order, 0])
    p1 = np.where(flip[:, None], seg.p[seg_order, 0], seg.p[seg_order, 1])
    n0 = np.where(flip[:, None], seg.normal[seg_order, 1], seg.normal[seg_order, 0])
    n1 = np.where(flip[:, None], seg.normal[seg_order, 0], seg.normal[seg_order, 1])
    last = np.cumsum(lengths) - 1
    points = _interleave_ends(p0, p1[last], lengths)
    normals = _interleave_ends(n0, n1[last], lengths)
    offsets = np.concatenate([[0], np.cumsum(lengths + 1)])
    kind = seg.kind[seg_order[last]]
    return Polylines(points, normals, offsets, seg_order, closed, kind)


JOIN_TURN_DEG = 60.0  # at a junction, two ends whose line turns less than this run on as one chain


def _junction_pairs(seg: Segments, order: np.ndarray, gid: np.ndarray, counts: np.ndarray,
                    new_group: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Ends meeting at junctions (keys with three or more ends: a rim where spokes meet it, a
    T) paired where the line goes straight on: greedily, the straightest pair first, while it
    turns less than JOIN_TURN_DEG. Pairing decides only which ends continue each other, by
    geometry, so the chains do not depend on segment order. Returns end ids (J,), (J,)."""
    starts = np.flatnonzero(new_group & (counts[gid] > 2))
    if len(starts) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    limit = -np.cos(np.radians(JOIN_TURN_DEG))
    out_a, out_b = [], []
    for st in starts.tolist():
        ends = order[st:st + counts[gid[st]]]
        s, e = ends // 2, ends % 2
        away = seg.p[s, 1 - e] - seg.p[s, e]                      # (k, 3) leaving the junction
        away /= np.maximum(np.linalg.norm(away, axis=1, keepdims=True), 1e-300)
        dots = away @ away.T
        i, j = np.triu_indices(len(ends), 1)
        ok = (dots[i, j] < limit) & (s[i] != s[j])
        i, j, dd = i[ok], j[ok], dots[i[ok], j[ok]]
        taken = np.zeros(len(ends), bool)
        for k in np.lexsort((np.maximum(ends[i], ends[j]), np.minimum(ends[i], ends[j]), dd)).tolist():
            if not (taken[i[k]] or taken[j[k]]):
                taken[i[k]] = taken[j[k]] = True
                out_a.append(ends[i[k]])
                out_b.append(ends[j[k]])
    return np.array(out_a, np.int64), np.array(out_b, np.int64)


def _canonical_loop_starts(seg: Segments, seg_order: np.ndarray, flip: np.ndarray, lengths: np.ndarray,
                           closed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start every closed chain at its lexicographically smallest point (x, then y, then z), not
    at whichever segment came first in the file: where a loop starts decides where its
    non-exact visibility splits fall, so face order would otherwise move lines."""
    if not closed.any():
        return seg_order, flip
    chain = np.repeat(np.arange(len(lengths)), lengths)
    start = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    pick = np.flatnonzero(closed[chain])
    p = np.where(flip[pick, None], seg.p[seg_order[pick], 1], seg.p[seg_order[pick], 0])
    order = pick[np.lexsort((p[:, 2], p[:, 1], p[:, 0], chain[pick]))]
    first = order[np.concatenate([[True], chain[order][1:] != chain[order][:-1]])]
    shift = np.zeros(len(lengths), np.int64)
    shift[chain[first]] = first - start[chain[first]]
    local = np.arange(len(chain)) - start[chain]
    src = start[chain] + (local + shift[chain]) % lengths[chain]
    return seg_order[src], flip[src]


def _interleave_ends(starts: np.ndarray, ends: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Per chain: its pieces' start points followed by its final end point."""
    total = int(lengths.sum()) + len(lengths)
    out = np.empty((total,) + starts.shape[1:], starts.dtype)
    chain_of_piece = np.repeat(np.arange(len(lengths)), lengths)
    pos = np.arange(len(starts)) + chain_of_piece
    out[pos] = starts
    out[np.cumsum(lengths + 1) - 1] = ends
    return out


def clip_polylines(pl: Polylines, planes: np.ndarray) -> Polylines:
    """Keep the parts of every chain where all ``planes`` (K, 4) give a·x + b >= 0.

    Chains cut by a plane split into several open chains. Pieces entirely inside are kept
    bit for bit, so the common case (nothing clipped) costs one pass.
    """
    if len(pl) == 0:
        return pl
    h = pl.points @ planes[:, :3].T + planes[:, 3]                # (N, K)
    inside = (h >= 0).all(axis=1)
    if inside.all():
        return pl
    po = pl.piece_offsets()
    out_pts, out_nrm, out_seg, out_closed, out_kind = [], [], [], [], []
    for c in range(len(pl)):
        a, b = pl.offsets[c], pl.offsets[c + 1]
        if inside[a:b].all():
            out_pts.append(pl.points[a:b])
            out_nrm.append(pl.normals[a:b])
            out_seg.append(pl.piece_seg[po[c]:po[c + 1]])
            out_closed.append(pl.closed[c])
            out_kind.append(pl.kind[c])
            continue
        run_p, run_n, run_s = [], [], []
        chain_first = {}
        if inside[a]:
            chain_first[c] = len(out_pts)  # the first run of this chain starts at its start

        def flush():
            if len(run_s):
                out_pts.append(np.array(run_p))
                out_nrm.append(np.array(run_n))
                out_seg.append(np.array(run_s, np.int64))
                out_closed.append(False)
                out_kind.append(pl.kind[c])
            run_p.clear()
            run_n.clear()
            run_s.clear()

        for i in range(a, b - 1):
            h0, h1 = h[i], h[i + 1]
            lo, hi = 0.0, 1.0
            for k in range(len(planes)):
                if h0[k] < 0 and h1[k] < 0:
                    lo, hi = 1.0, 0.0
                    break
                if h0[k] < 0:
                    lo = max(lo, h0[k] / (h0[k] - h1[k]))
                elif h1[k] < 0:
                    hi = min(hi, h0[k] / (h0[k] - h1[k]))
            if lo >= hi:
                flush()
                continue
            p0, p1 = pl.points[i], pl.points[i + 1]
            n0, n1 = pl.normals[i], pl.normals[i + 1]
            if lo > 0 or not run_s:
                flush()
                run_p.append(p0 + lo * (p1 - p0))
                run_n.append(n0 + lo * (n1 - n0))
            run_p.append(p0 + hi * (p1 - p0))
            run_n.append(n0 + hi * (n1 - n0))
            run_s.append(pl.piece_seg[po[c] + i - a])
            if hi < 1:
                flush()
        open_at_end = len(run_s) > 0
        flush()
        first_run = chain_first.get(c)
        if pl.closed[c] and open_at_end and first_run is not None and first_run != len(out_pts) - 1:
            # a closed chain cut by the view volume: the run through its start is one piece
            tail = len(out_pts) - 1
            out_pts[first_run] = np.vstack([out_pts[tail], out_pts[first_run][1:]])
            out_nrm[first_run] = np.vstack([out_nrm[tail], out_nrm[first_run][1:]])
            out_seg[first_run] = np.concatenate([out_seg[tail], out_seg[first_run]])
            for lst in (out_pts, out_nrm, out_seg, out_closed, out_kind):
                lst.pop()
    if not out_pts:
        return Polylines(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(1, np.int64),
                         np.zeros(0, np.int64), np.zeros(0, bool), np.zeros(0, np.int8))
    lengths = np.array([len(p) for p in out_pts])
    return Polylines(np.concatenate(out_pts), np.concatenate(out_nrm),
                     np.concatenate([[0], np.cumsum(lengths)]), np.concatenate(out_seg),
                     np.array(out_closed, bool), np.array(out_kind, np.int8))


def view_planes(camera, diagonal: float, guard: float = 2.0) -> np.ndarray:
    """(K, 4) world-space half-spaces: in front of the near plane, and inside a frustum ``guard``
    times wider than the image (so nothing projects to huge coordinates)."""
    rows = []
    fwd, right, up = camera.forward, camera.right, camera.true_up
    if camera.ortho:
        half_h = 0.5 * camera.ortho_height * guard
        half_w = half_h * camera.width / camera.height
        c = camera.target
        for axis, half in ((right, half_w), (up, half_h)):
            rows.append(np.r_[axis, half - axis @ c])
            rows.append(np.r_[-axis, half + axis @ c])
        return np.array(rows)
    near = 1e-6 * diagonal
    rows.append(np.r_[fwd, -(fwd @ camera.eye) - near])
    tan_v = np.tan(np.radians(camera.fov_deg) / 2) * guard
    tan_h = tan_v * camera.width / camera.height
    for axis, tan in ((right, tan_h), (up, tan_v)):
        for sgn in (1, -1):
            nrm = tan * fwd - sgn * axis       # tan*z - sgn*x >= 0
            rows.append(np.r_[nrm, -(nrm @ camera.eye)])
    return np.array(rows)


def _walk(partner: np.ndarray, n: int):
    """(segments in chain order (n,), flipped (n,), chain lengths (C,), closed (C,)) of the
    chains through ``partner`` (2n,): from free ends in ascending order, then the loops."""
    visited = np.zeros(n, bool)
    chain_segs: list[list[int]] = []
    chain_flip: list[list[bool]] = []
    closed: list[bool] = []
    partner_l = partner.tolist()

    def walk(start_inc: int) -> None:
        segs, flips = [], []
        inc = start_inc
        is_closed = False
        while True:
            s = inc >> 1
            visited[s] = True
            segs.append(s)
            flips.append(bool(inc & 1))
            nxt = partner_l[inc ^ 1]
            if nxt < 0:
                break
            if visited[nxt >> 1]:
                is_closed = nxt == start_inc
                break
            inc = nxt
        chain_segs.append(segs)
        chain_flip.append(flips)
        closed.append(is_closed)

    ends = np.flatnonzero(partner < 0)
    for inc in ends.tolist():
        if not visited[inc >> 1]:
            walk(inc)
    for s in np.flatnonzero(~visited).tolist():
        if not visited[s]:
            walk(2 * s)

    lengths = np.array([len(c) for c in chain_segs])
    seg_order = np.fromiter((s for c in chain_segs for s in c), np.int64, int(lengths.sum()))
    flip = np.fromiter((f for c in chain_flip for f in c), bool, int(lengths.sum()))
    closed = np.array(closed, bool)
    return seg_order, flip, lengths, closed
