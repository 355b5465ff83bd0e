"""Joining strokes that continue each other end to end, whatever their line type.

Chaining (lines/chains) links segments of one type through shared mesh vertices. On a mixed
model an outline is often made of several types in a row: an interpolated contour runs into an
open boundary, which runs into a mesh silhouette along a crease; a visible run of one chain
ends within a pixel of a visible run of another. Drawn separately, each piece gets its own ends
(round caps, tapers, dashes restarting), and the drawing looks fragmented. A pen would draw
them as one line, so they become one stroke when

* their ends are within JOIN_PX of each other in the image,
* the line turns by less than JOIN_TURN degrees there (a corner or a T stays two strokes),
* they have the same QI, object, names and the same line sets select them (``key``), so the
  joined stroke is drawn exactly as its parts would be.

The joined stroke's type is that of its longest part; ``parts`` lists where each type starts.
Ends are paired greedily, nearest first (ties by stroke order), each end at most once, so the
result depends only on the strokes' geometry and order.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable
from dataclasses import replace

import numpy as np

from nprcli.visibility.strokes import Stroke

JOIN_PX = 1.0        # stroke ends at most this far apart (px) may be joined ...
JOIN_TURN = 60.0     # ... where the line turns less than this (degrees), as chains do
TANGENT_PX = 2.0     # an end's direction: from the point this far back along the stroke
SAME_PX = 1e-6       # joined ends this close are one point (rounding apart, at any model scale)


def end_directions(xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit directions (2,) pointing out of the stroke at its first and last point, from the
    point TANGENT_PX back along it (or its far end when it is shorter); zero when degenerate."""
    seg = np.hypot(*np.diff(xy, axis=0).T)
    arc = np.concatenate([[0.0], np.cumsum(seg)])

    def out(from_end: np.ndarray, arc_from_end: np.ndarray) -> np.ndarray:
        k = min(int(np.searchsorted(arc_from_end, TANGENT_PX)), len(from_end) - 1)
        v = from_end[0] - from_end[k]
        n = float(np.hypot(*v))
        return v / n if n > 0 else np.zeros(2)

    return out(xy, arc), out(xy[::-1], arc[-1] - arc[::-1])


def _links(strokes: list[Stroke], keys: list) -> list[tuple[int, int]]:
    """Pairs of end ids (2 * stroke + 0 for its first point, + 1 for its last) to join."""
    open_ids = [i for i, s in enumerate(strokes) if not s.closed and len(s.xy) >= 2]
    if len(open_ids) < 2:
        return []
    ends = np.array([[strokes[i].xy[0], strokes[i].xy[-1]] for i in open_ids]).reshape(-1, 2)
    dirs = np.array([end_directions(strokes[i].xy) for i in open_ids]).reshape(-1, 2)
    end_id = (2 * np.repeat(open_ids, 2) + np.tile([0, 1], len(open_ids))).astype(np.int64)
    # neighbours through a grid of JOIN_PX cells: each end against the ends of its 3x3 cells
    cell = np.floor(ends / JOIN_PX).astype(np.int64)
    buckets: dict[tuple[int, int], list[int]] = {}
    for k, (cx, cy) in enumerate(cell.tolist()):
        buckets.setdefault((cx, cy), []).append(k)
    cand = []
    cos_limit = np.cos(np.radians(JOIN_TURN))
    for a, (cx, cy) in enumerate(cell.tolist()):
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                for b in buckets.get((cx + dx, cy + dy), ()):
                    if b <= a or b // 2 == a // 2:
                        continue
                    ia, ib = open_ids[a // 2], open_ids[b // 2]
                    dist = float(np.hypot(*(ends[a] - ends[b])))
                    if dist > JOIN_PX or keys[ia] != keys[ib]:
                        continue
                    # smooth when the way out of one end is the way into the other
                    if float(-(dirs[a] @ dirs[b])) < cos_limit:
                        continue
                    cand.append((dist, int(end_id[a]), int(end_id[b])))
    cand.sort()
    used: set[int] = set()
    parent = list(range(len(strokes)))

    def root(x: int) -> int:
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    links = []
    for _, ea, eb in cand:
        if ea in used or eb in used:
            continue
        ra, rb = root(ea // 2), root(eb // 2)
        if ra == rb:   # closing a loop: only once every other end of it is taken
            links.append((ea, eb))
            used.update((ea, eb))
            continue
        parent[max(ra, rb)] = min(ra, rb)
        used.update((ea, eb))
        links.append((ea, eb))
    return links


def join_strokes(strokes: list[Stroke], key: Callable[[Stroke], Hashable]) -> list[Stroke]:
    """Strokes with every end-to-end continuation (see the module docstring) joined; a joined
    stroke takes the place of its first part in the list."""
    keys = [(s.qi, s.obj, s.object_name, s.material, s.group, key(s)) for s in strokes]
    links = _links(strokes, keys)
    if not links:
        return strokes
    partner: dict[int, int] = {}
    for ea, eb in links:
        partner[ea], partner[eb] = eb, ea
    done = np.zeros(len(strokes), bool)
    out: list[Stroke] = []
    for i, s in enumerate(strokes):
        if done[i]:
            continue
        if 2 * i not in partner and 2 * i + 1 not in partner:
            out.append(s)
            done[i] = True
            continue
        path, closed = _walk(i, partner)
        for j, _ in path:
            done[j] = True
        out.append(_concatenate([(strokes[j], rev) for j, rev in path], closed))
    return out


def _walk(i: int, partner: dict[int, int]) -> tuple[list[tuple[int, bool]], bool]:
    """The strokes linked with stroke i in drawing order as (stroke, reversed), and whether they
    close a loop. End ids: 2 * stroke (its first point), 2 * stroke + 1 (its last). A loop
    starts at stroke i going forward; an open path at whichever free end has the lower id."""
    e, closed = 2 * i, False      # walk back from i's first point to a free end
    while e in partner:
        if partner[e] // 2 == i:   # came round to i's last point: a loop
            closed = True
            break
        e = partner[e] ^ 1         # through the linked stroke to its other end
    entry = 2 * i if closed else e
    path = []
    while True:
        j, rev = entry // 2, entry % 2 == 1
        path.append((j, rev))
        exit_end = entry ^ 1
        if exit_end not in partner or (closed and partner[exit_end] == 2 * i):
            break
        entry = partner[exit_end]
    if not closed and exit_end < e:  # the other free end comes first
        path = [(j, not rev) for j, rev in reversed(path)]
    return path, closed


def _concatenate(parts: list[tuple[Stroke, bool]], closed: bool) -> Stroke:
    """One stroke of ``parts`` (stroke, reversed) end to start; a junction point both have
    (within SAME_PX) is kept once, a gap under JOIN_PX is bridged by the segment between the two ends."""
    arrays = {name: [] for name in ("xy", "depth", "xyz", "normal", "face")}
    starts, kinds, lengths = [], [], []
    n = 0
    for k, (s, rev) in enumerate(parts):
        sl = slice(None, None, -1) if rev else slice(None)
        xy = s.xy[sl]
        skip = 1 if k > 0 and float(np.hypot(*(xy[0] - arrays["xy"][-1][-1]))) <= SAME_PX else 0
        for name in arrays:
            arrays[name].append(getattr(s, name)[sl][skip:])
        starts.append(max(n - skip, 0) if k else 0)
        kinds.append(s.kind)
        lengths.append(s.length())
        n += len(xy) - skip
    joined = {name: np.concatenate(v) for name, v in arrays.items()}
    if closed:   # a loop repeats its first point exactly (in place of a copy a rounding away)
        xy = joined["xy"]
        same = len(xy) > 1 and float(np.hypot(*(xy[-1] - xy[0]))) < 1e-9
        for name in joined:
            a = joined[name]
            joined[name] = np.concatenate([a[:-1] if same else a, a[:1]])
    total: dict[str, float] = {}
    for kind, length in zip(kinds, lengths):
        total[kind] = total.get(kind, 0.0) + length
    kind = max(total, key=lambda t: (total[t], -kinds.index(t)))
    merged = []   # (start point, type) where the type changes
    for st, kd in zip(starts, kinds):
        if not merged or merged[-1][1] != kd:
            merged.append((st, kd))
    first = parts[0][0]
    return replace(first, kind=kind, closed=closed, parts=tuple(merged) if len(merged) > 1 else (), **joined)
