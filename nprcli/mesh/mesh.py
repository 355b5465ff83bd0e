"""A cleaned triangle mesh with the topology every feature-line stage needs.

All objects of a file go into one :class:`Mesh` (one BVH, one set of arrays); ``face_object``
keeps them apart. Vertices are welded per object, so objects never share topology.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import NamedTuple

import numpy as np

from nprcli.mesh.corners import CornerNormals
from nprcli.mesh.load import RawObject

WELD_RELATIVE = 1e-9  # weld grid, relative to the bounding-box diagonal: seams and exact duplicates only


def _box(vertices: np.ndarray) -> tuple[np.ndarray, float]:
    """Low corner (3,) and diagonal length (1 when there is no extent) of (V, 3) vertices."""
    lo = vertices.min(0)
    return lo, float(np.linalg.norm(vertices.max(0) - lo)) or 1.0


def _weld(vertices: np.ndarray, faces: np.ndarray, lo: np.ndarray, diag: float) -> tuple[np.ndarray, np.ndarray, int]:
    """Merge vertices closer than a diagonal-relative grid; returns (vertices, faces, merged).
    ``lo`` and ``diag`` are the vertices' ``_box``."""
    q = np.round((vertices - lo) / (diag * WELD_RELATIVE)).astype(np.int64)
    if _all_distinct(q):  # the common case: nothing to merge, ids stay as they are
        return vertices, faces, 0
    first, inverse = _same_rows(q)
    order = np.argsort(first, kind="stable")  # keep first-seen order: deterministic and stable ids
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    used_vertices = vertices[first[order]]
    new_faces = rank[inverse][faces]
    return used_vertices, new_faces, len(vertices) - len(used_vertices)


_H1, _H2 = np.uint64(0x9E3779B97F4A7C15), np.uint64(0xC2B2AE3D27D4EB4F)


def _row_hash(q: np.ndarray) -> np.ndarray:
    """(N,) int64 hash of (N, 3) int rows; equal rows hash equal."""
    u = q.astype(np.uint64)
    return ((u[:, 0] * _H1 ^ u[:, 1]) * _H2 ^ u[:, 2]).view(np.int64)


def _all_distinct(q: np.ndarray) -> bool:
    """True when no two rows of (N, 3) ints are equal (distinct hashes prove it)."""
    h = np.sort(_row_hash(q))
    return not (h[1:] == h[:-1]).any()


def _same_rows(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Groups of equal rows of (N, 3) ints, in no particular group order: (first index of each
    group, group of each row). Rows too wide to pack into one int64 are hashed into one, and
    the grouping is checked row by row (``unique_rows`` if a hash ever collides)."""
    if len(q) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    _, first, inverse = np.unique(_row_hash(q), return_index=True, return_inverse=True)
    inverse = inverse.reshape(-1)
    if np.array_equal(q[first][inverse], q):
        return first, inverse
    return unique_rows(q)


def _distinct_faces(f: np.ndarray, n_vertices: int) -> np.ndarray:
    """Ids (ascending) of the first of each set of faces on the same three vertices."""
    a, b, c = f[:, 0], f[:, 1], f[:, 2]
    lo, hi = np.minimum(np.minimum(a, b), c), np.maximum(np.maximum(a, b), c)
    n = n_vertices + 1
    if n ** 3 < 2 ** 62:  # one sort of packed keys says whether any face repeats
        key = np.sort((lo * n + (a + b + c - lo - hi)) * n + hi)
        if not (key[1:] == key[:-1]).any():
            return np.arange(len(f))
    first, _ = unique_rows(np.sort(f, axis=1))
    first.sort()
    return first


def _edge_vectors(vertices: np.ndarray, faces: np.ndarray) -> tuple[list, list]:
    """Edge vectors p1 - p0 and p2 - p0 of every face, each as three (F,) coordinate columns
    (gathered column by column from contiguous copies: about twice as fast as (F, 3) rows)."""
    cols = vertices.T.copy()
    corners = faces.T.copy()
    p0 = [c[corners[0]] for c in cols]
    return [c[corners[1]] - q for c, q in zip(cols, p0)], [c[corners[2]] - q for c, q in zip(cols, p0)]


def _cross(e1: list, e2: list) -> np.ndarray:
    """(F, 3) cross products of edge vectors given as coordinate columns."""
    out = np.empty((len(e1[0]), 3), e1[0].dtype)
    out[:, 0] = e1[1] * e2[2] - e1[2] * e2[1]
    out[:, 1] = e1[2] * e2[0] - e1[0] * e2[2]
    out[:, 2] = e1[0] * e2[1] - e1[1] * e2[0]
    return out


def face_cross(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(F, 3) edge cross products (p1 - p0) x (p2 - p0): twice the area, along the normal
    (the same bits as np.cross, without its temporaries)."""
    return _cross(*_edge_vectors(vertices, faces))


def scatter_add(index: np.ndarray, values: np.ndarray, n: int) -> np.ndarray:
    """(n, K) sums of (M, K) values by index — np.add.at, but through bincount (~10x faster)."""
    return np.stack([np.bincount(index, weights=values[:, k], minlength=n) for k in range(values.shape[1])],
                    axis=1)


def unique_rows(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Like ``np.unique(a, axis=0, return_index=True, return_inverse=True)`` for (N, K) ints,
    via lexsort (several times faster). Returns (first index of each group, group of each row)."""
    if len(a) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    lo = a.min(axis=0)
    span = a.max(axis=0) - lo + 1
    bits = [int(x).bit_length() for x in span]
    if sum(bits) <= 62:  # pack each row into one int64 and sort that (several times faster)
        packed = np.zeros(len(a), np.int64)
        for k in range(a.shape[1]):
            packed = (packed << bits[k]) | (a[:, k] - lo[k])
        _, first, inverse = np.unique(packed, return_index=True, return_inverse=True)
        return first, inverse.reshape(-1)
    order = np.lexsort(a.T[::-1])
    s = a[order]
    new = np.concatenate([[True], np.any(s[1:] != s[:-1], axis=1)])
    group_sorted = np.cumsum(new) - 1
    inverse = np.empty(len(a), np.int64)
    inverse[order] = group_sorted
    first = order[new]  # lexsort is stable: the first row of each group in input order
    return first, inverse


def orient_faces(vertices: np.ndarray, faces: np.ndarray, table=None) -> tuple[np.ndarray, int]:
    """Make the winding consistent across every manifold edge, per connected patch, and point
    closed patches outward (positive signed volume), open ones the way most faces already
    were. Returns (faces, number flipped). Non-manifold edges do not propagate orientation.
    ``table`` is ``_edge_table(faces, len(vertices))`` when the caller has it already.

    A breadth-first walk over faces, only when some edge has both faces running it the same
    way (clean meshes pay one vectorized check)."""
    nf = len(faces)
    if table is None:
        table = _edge_table(faces, len(vertices))
    _, _, counts, halves = table
    a = faces.reshape(-1)
    pair = counts == 2
    h0, h1 = halves[pair, 0], halves[pair, 1]
    same = a[h0] == a[h1]                    # both faces run the edge the same way: inconsistent
    if not same.any():
        return faces, 0
    f0, f1 = h0 // 3, h1 // 3
    # face adjacency (CSR) with the parity of each link
    src = np.concatenate([f0, f1])
    dst = np.concatenate([f1, f0])
    par = np.concatenate([same, same]).astype(np.int8)
    o = np.argsort(src, kind="stable")
    src, dst, par = src[o], dst[o], par[o]
    start = np.searchsorted(src, np.arange(nf + 1))
    sign = np.zeros(nf, np.int8)            # 0 unvisited, +1 keep, -1 flip
    patch = np.full(nf, -1, np.int64)
    dst_l, par_l, start_l = dst.tolist(), par.tolist(), start.tolist()
    sign_l = [0] * nf
    patch_l = [-1] * nf
    n_patch = 0
    from collections import deque
    for seed in range(nf):
        if sign_l[seed]:
            continue
        sign_l[seed], patch_l[seed] = 1, n_patch
        queue = deque([seed])
        while queue:
            f = queue.popleft()
            for k in range(start_l[f], start_l[f + 1]):
                g = dst_l[k]
                if not sign_l[g]:
                    sign_l[g] = -sign_l[f] if par_l[k] else sign_l[f]
                    patch_l[g] = n_patch
                    queue.append(g)
        n_patch += 1
    sign, patch = np.array(sign_l, np.int8), np.array(patch_l, np.int64)
    # per patch: outward if closed (signed volume), else the majority
    tri = vertices[faces]
    vol = np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])) * sign
    patch_vol = np.bincount(patch, weights=vol, minlength=n_patch)
    patch_major = np.bincount(patch, weights=sign.astype(float), minlength=n_patch)
    open_patch = np.zeros(n_patch, bool)
    open_patch[patch[halves[counts == 1, 0] // 3]] = True
    turn = np.where(open_patch, patch_major < 0, patch_vol < 0)
    final = np.where(turn[patch], -sign, sign)
    flip = final < 0
    out = faces.copy()
    out[flip] = out[flip][:, ::-1]
    return out, int(flip.sum())


# A face is degenerate when its height over its longest edge is below SLIVER_RATIO of that edge
# (2 * area < SLIVER_RATIO * longest**2: needles and collinear slivers, whatever the scale), or
# when its longest edge is below POINT_RELATIVE of the object's diagonal (a point: ten weld grid
# cells; coincident vertices straddling a cell boundary escape the weld). The thinnest face of
# the shared test models has a ratio of 9.4e-4 (nefertiti; most are above 1e-2); collinear
# slivers come out near 1e-14 in float64 and up to ~1e-5 when stored in float32. SLIVER_RATIO is
# also the tolerance for "at an end of the longest edge": a needle's short edge is collapsed, a
# vertex farther inside is a T-junction.
SLIVER_RATIO = 1e-4
POINT_RELATIVE = 1e-8
REPAIR_PASSES = 8  # collapse, split, look again: a split can leave a needle for the next pass


def _shape(vertices: np.ndarray, faces: np.ndarray, point: float) -> tuple[np.ndarray, np.ndarray]:
    """Cross products (F, 3) (the same bits as ``face_cross``) and (F,) True for degenerate
    faces (see SLIVER_RATIO); ``point`` is the edge length below which a face is a point."""
    e1, e2 = _edge_vectors(vertices, faces)
    cross = _cross(e1, e2)
    l1 = e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2]
    l2 = e2[0] * e2[0] + e2[1] * e2[1] + e2[2] * e2[2]
    l3 = l1 + l2 - 2.0 * (e1[0] * e2[0] + e1[1] * e2[1] + e1[2] * e2[2])  # |p2 - p1|**2
    longest = np.maximum(np.maximum(l1, l2), l3)
    twice_area2 = cross[:, 0] * cross[:, 0] + cross[:, 1] * cross[:, 1] + cross[:, 2] * cross[:, 2]
    return cross, (twice_area2 < (SLIVER_RATIO * longest) ** 2) | (longest < point * point)


def _edge_lengths2(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(F, 3) squared length of face edge k (corner k -> corner k + 1)."""
    p = vertices[faces]
    d = p[:, [1, 2, 0]] - p
    return np.einsum("ijk,ijk->ij", d, d)


def _collapse_pairs(vertices: np.ndarray, faces: np.ndarray, point: float) -> np.ndarray:
    """(K, 2) vertex pairs to merge so that degenerate faces (S, 3) collapse: every corner of a
    point-like face, and a needle's short edge (the corner opposite the longest edge within
    SLIVER_RATIO of that edge's length from one of its ends)."""
    l2 = _edge_lengths2(vertices, faces)
    rows = np.arange(len(faces))
    k = l2.argmax(axis=1)                      # longest edge: corner k -> k + 1
    longest = l2[rows, k]
    near_end = np.where(l2[rows, (k + 1) % 3] < l2[rows, (k + 2) % 3], (k + 1) % 3, k)
    short = np.minimum(l2[rows, (k + 1) % 3], l2[rows, (k + 2) % 3])
    tiny = longest < point * point
    needle = ~tiny & (short < SLIVER_RATIO ** 2 * longest)
    apex = faces[rows, (k + 2) % 3]
    return np.concatenate([faces[tiny][:, [0, 1]], faces[tiny][:, [0, 2]],
                           np.stack([apex[needle], faces[needle, near_end[needle]]], axis=1)])


def _merge_groups(pairs: np.ndarray, n_vertices: int) -> tuple[np.ndarray, int]:
    """(V,) vertex map sending every vertex joined by (K, 2) pairs to the smallest id of its
    group (that vertex keeps its position), and the number of vertices merged away."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    ids, local = np.unique(pairs, return_inverse=True)
    local = local.reshape(-1, 2)
    graph = coo_matrix((np.ones(len(local)), (local[:, 0], local[:, 1])), shape=(len(ids), len(ids)))
    n_groups, group = connected_components(graph, directed=False)
    smallest = np.full(n_groups, n_vertices, np.int64)
    np.minimum.at(smallest, group, ids)
    label = np.arange(n_vertices)
    label[ids] = smallest[group]
    return label, len(ids) - n_groups


def _sliver_ends(vertices: np.ndarray, slivers: np.ndarray) -> np.ndarray:
    """(S, 3) rows (a, m, b) of degenerate faces: (a, b) the longest edge, m the corner between."""
    k = _edge_lengths2(vertices, slivers).argmax(axis=1)
    rows = np.arange(len(slivers))
    return np.stack([slivers[rows, k], slivers[rows, (k + 2) % 3], slivers[rows, (k + 1) % 3]], axis=1)


def _edge_use(faces: np.ndarray, pairs: np.ndarray, n_vertices: int) -> tuple[np.ndarray, np.ndarray]:
    """For (Q, 2) vertex pairs: (Q,) how many faces have each as an edge, and (Q,) the
    half-edge 3 * face + k (corner k -> k + 1) of the first of them, -1 where none. Only the
    faces at the pairs' vertices are sorted."""
    at = np.zeros(n_vertices, bool)
    at[pairs.reshape(-1)] = True
    near = np.flatnonzero(at[faces].any(axis=1))
    if not len(near):
        return np.zeros(len(pairs), np.int64), np.full(len(pairs), -1)
    start, end = faces[near].reshape(-1), faces[near][:, [1, 2, 0]].reshape(-1)
    n = n_vertices + 1
    key = np.minimum(start, end) * n + np.maximum(start, end)
    order = np.argsort(key, kind="stable")
    sorted_key = key[order]
    want = pairs.min(axis=1) * n + pairs.max(axis=1)
    lo, hi = np.searchsorted(sorted_key, want, "left"), np.searchsorted(sorted_key, want, "right")
    h = order[np.minimum(lo, len(order) - 1)]
    return hi - lo, np.where(hi > lo, 3 * near[h // 3] + h % 3, -1)


def _split_t_junctions(faces: np.ndarray, slivers: np.ndarray, n_vertices: int) -> tuple[np.ndarray, int]:
    """Faces with the T-junctions that removed slivers (S, 3) rows (a, m, b) had filled closed.
    Where edge ab has one face while am or mb is open too, the sliver was all that joined them:
    that face (x, y, z), x -> y along ab, becomes (x, m, z) and (m, y, z) (same winding). Where
    am and mb have no faces (a sliver on a new vertex) or ab has two, nothing is split. Repeated
    while some split happens (a chain of slivers along one edge needs one round per vertex).
    Returns (faces, number of faces split)."""
    splits = 0
    while len(slivers) and len(faces):
        a, m, b = slivers.T
        ends = np.concatenate([np.stack(p, axis=1) for p in ((a, b), (a, m), (m, b))])
        count, half = _edge_use(faces, ends, n_vertices)
        count, half = count.reshape(3, -1), half[: len(slivers)]
        face, corner = half // 3, half % 3
        go = np.flatnonzero((count[0] == 1) & ((count[1] == 1) | (count[2] == 1))
                            & (faces[face, (corner + 2) % 3] != m))
        go = go[np.unique(face[go], return_index=True)[1]]  # one split per face and round
        if not len(go):
            break
        g, j, mid = face[go], corner[go], m[go]
        x, y, z = faces[g, j], faces[g, (j + 1) % 3], faces[g, (j + 2) % 3]
        faces = np.concatenate([faces, np.stack([mid, y, z], axis=1)])
        faces[g] = np.stack([x, mid, z], axis=1)
        splits += len(g)
        slivers = np.delete(slivers, go, axis=0)
    return faces, splits


class _Slivers(NamedTuple):
    """Result of ``_remove_slivers``: faces (F, 3), their cross products (F, 3), and the counts
    of degenerate faces removed, vertices merged and faces split."""

    faces: np.ndarray
    cross: np.ndarray
    dropped: int
    merged: int
    split: int


def _remove_slivers(vertices: np.ndarray, faces: np.ndarray, diagonal: float) -> _Slivers:
    """Faces (F, 3) without degenerate ones (see SLIVER_RATIO), their neighbours kept joined:
    needles and point-like faces collapse (their short edges' vertices merge, every face on such
    an edge goes), collinear slivers go and the faces they glued at a T-junction are split at
    its vertex. Clean meshes pay one pass over the faces (the cross products are kept)."""
    point = POINT_RELATIVE * diagonal
    n_in, merged, split = len(faces), 0, 0
    for _ in range(REPAIR_PASSES):
        cross, bad = _shape(vertices, faces, point)
        if not bad.any():
            return _Slivers(faces, cross, n_in + split - len(faces), merged, split)
        pairs = _collapse_pairs(vertices, faces[bad], point)
        if len(pairs):
            label, n = _merge_groups(pairs, len(vertices))
            merged += n
            faces = label[faces]
            faces = faces[(faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])]
        else:
            slivers = _sliver_ends(vertices, faces[bad])
            faces, n = _split_t_junctions(faces[~bad], slivers, len(vertices))
            split += n
            if not n:  # nothing new to look at
                return _Slivers(faces, cross[~bad], n_in + split - len(faces), merged, split)
    cross, bad = _shape(vertices, faces, point)  # out of passes: what is left goes as it is
    faces, cross = faces[~bad], cross[~bad]
    return _Slivers(faces, cross, n_in + split - len(faces), merged, split)


@dataclass
class CleanReport:
    """What cleaning changed, for ``npr info`` and ``--stats``."""

    welded: int = 0
    degenerate_dropped: int = 0
    near_degenerate_dropped: int = 0     # needles, collinear slivers, point-like faces
    sliver_vertices_merged: int = 0      # to collapse needles' short edges and point-like faces
    t_junctions_split: int = 0           # faces split at a removed sliver's middle vertex
    duplicate_faces_dropped: int = 0
    unreferenced_dropped: int = 0
    zero_area: int = 0
    faces_reoriented: int = 0


SPLIT_SORT = 2_000_000  # keys from here are sorted in two halves on two threads


def _stable_order(keys: np.ndarray, middle: int) -> np.ndarray:
    """``np.argsort(keys, kind="stable")``; big arrays as two halves (keys below ``middle`` and
    the rest) sorted on two threads. Equal keys fall in one half and keep their order there, so
    the result is the same."""
    if len(keys) < SPLIT_SORT:
        return np.argsort(keys, kind="stable")
    low = keys < middle
    parts = [np.flatnonzero(low), np.flatnonzero(~low)]
    from concurrent.futures import ThreadPoolExecutor
    with ThreadPoolExecutor(max_workers=2) as pool:
        orders = list(pool.map(lambda ids: ids[np.argsort(keys[ids], kind="stable")], parts))
    return np.concatenate(orders)


def _edge_table(f: np.ndarray, n_vertices: int):
    """(edges (E, 2) sorted rows, face_edges (F, 3), counts (E,), half-edges (E, 2) of the first
    two faces, -1 where none) for faces f; half-edge h = 3*face + k runs f[k] -> f[k+1]."""
    start_v = f.reshape(-1)
    end_v = f[:, [1, 2, 0]].reshape(-1)
    lo, hi = np.minimum(start_v, end_v), np.maximum(start_v, end_v)
    packed = lo * (n_vertices + 1) + hi
    order = _stable_order(packed, (n_vertices // 2) * (n_vertices + 1))  # "first two faces" is deterministic
    sp = packed[order]
    new = np.empty(len(sp), bool)
    if len(sp):
        new[0] = True
        np.not_equal(sp[1:], sp[:-1], out=new[1:])
    start = np.flatnonzero(new)
    counts = np.diff(np.append(start, len(sp)))
    inverse = np.empty(len(packed), np.int64)
    inverse[order] = np.cumsum(new) - 1
    h0 = order[start]
    edges = np.stack([lo[h0], hi[h0]], axis=1)
    h1 = np.where(counts >= 2, order[np.minimum(start + 1, len(order) - 1)], -1)
    return edges, inverse.reshape(-1, 3), counts, np.stack([h0, h1], axis=1)


class _Cleaned(NamedTuple):
    """One cleaned object: vertices (V, 3), faces (F, 3), its report, edge table (see
    ``_edge_table``, local ids), face cross products (F, 3), the faces right after welding
    (for recognising repeated copies; None once not needed) and which of the welded vertices
    are kept ((V_welded,) bool; None: all)."""

    vertices: np.ndarray
    faces: np.ndarray
    report: CleanReport
    table: tuple
    cross: np.ndarray
    welded: np.ndarray | None
    kept: np.ndarray | None = None


def _clean_object(o: RawObject, like: _Cleaned | None = None) -> _Cleaned:
    """Drop unreferenced vertices, weld seams, drop degenerate and duplicate faces, remove
    near-degenerate ones (``_remove_slivers``) and orient the winding. ``like`` is the cleaned
    result of an object with the same raw faces (a repeated part: instances, arrays of copies):
    when welding groups this object's vertices the same way, everything after welding depends
    on the faces alone and is taken over (if none of its faces is degenerate here: a copy
    scaled unevenly can have slivers the original has not)."""
    r = CleanReport()
    f = o.faces
    used = np.flatnonzero(np.bincount(f.reshape(-1), minlength=len(o.vertices)))
    r.unreferenced_dropped = len(o.vertices) - len(used)
    if r.unreferenced_dropped:
        remap = np.full(len(o.vertices), -1, np.int64)
        remap[used] = np.arange(len(used))
        v, f = o.vertices[used], remap[f]
    else:
        v, f = o.vertices, f.astype(np.int64, copy=False)
    lo, diagonal = _box(v)
    v, f, r.welded = _weld(v, f, lo, diagonal)
    if like is not None and like.welded is not None and not like.report.faces_reoriented \
            and len(v) == (len(like.vertices) if like.kept is None else len(like.kept)) \
            and np.array_equal(f, like.welded):
        kept_v = v if like.kept is None else v[like.kept]
        cross, bad = _shape(kept_v, like.faces, POINT_RELATIVE * diagonal)
        if not bad.any():
            return _Cleaned(kept_v, like.faces, replace(like.report), like.table, cross, None)
    welded, welded_count = f, len(v)
    ok = (f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])
    r.degenerate_dropped = int((~ok).sum())
    f = _distinct(f[ok], len(v), r)
    s = _remove_slivers(v, f, diagonal)
    f, cross = s.faces, s.cross
    r.near_degenerate_dropped, r.sliver_vertices_merged, r.t_junctions_split = s.dropped, s.merged, s.split
    if s.merged:  # merging can make faces that were apart the same
        first = _distinct_faces(f, len(v))
        r.duplicate_faces_dropped += len(f) - len(first)
        f, cross = f[first], cross[first]
    kept = None
    if r.degenerate_dropped or s.dropped:
        v, f, kept = _drop_unused(v, f)
        r.unreferenced_dropped += welded_count - len(v) - s.merged  # left without faces
    table = _edge_table(f, len(v))        # shared by orientation and every later edge stage
    f, r.faces_reoriented = orient_faces(v, f, table)
    if r.faces_reoriented:
        table = _edge_table(f, len(v))
        cross = face_cross(v, f)
    return _Cleaned(v, f, r, table, cross, welded, kept)


def _distinct(f: np.ndarray, n_vertices: int, r: CleanReport) -> np.ndarray:
    """Faces (F, 3) without repeats of the same three vertices (counted in ``r``)."""
    if not len(f):
        return f
    first = _distinct_faces(f, n_vertices)
    r.duplicate_faces_dropped += len(f) - len(first)
    return f[first] if len(first) < len(f) else f


def _drop_unused(v: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Vertices (V', 3) some face uses, faces renumbered, and (V,) which were kept (None: all)."""
    used = np.bincount(f.reshape(-1), minlength=len(v)) > 0
    if used.all():
        return v, f, None
    return v[used], (np.cumsum(used) - 1)[f], used


def _repeats(objects: list[RawObject]) -> list[int]:
    """For each object, the index of the first object with the same vertex count and the
    same faces (itself if none)."""
    first_of: dict[tuple, list[int]] = {}
    out = []
    for i, o in enumerate(objects):
        bucket = first_of.setdefault((len(o.vertices), o.faces.shape), [])
        match = next((j for j in bucket if np.array_equal(objects[j].faces, o.faces)), None)
        if match is None:
            bucket.append(i)
            match = i
        out.append(match)
    return out


def row_norm(a: np.ndarray) -> np.ndarray:
    """(N,) lengths of (N, 3) rows, in a fixed evaluation order (the same bits everywhere)."""
    return np.sqrt(a[:, 0] * a[:, 0] + a[:, 1] * a[:, 1] + a[:, 2] * a[:, 2])


def unit_normals(cross: np.ndarray, area_epsilon: float) -> np.ndarray:
    """(F, 3) unit normals from edge cross products (F, 3); zero rows where the face has no
    area (never NaN)."""
    length = row_norm(cross)
    ok = length > 2 * area_epsilon
    out = np.zeros_like(cross)
    np.divide(cross, length[:, None], out=out, where=ok[:, None])
    return out


def winding_flipped(faces: np.ndarray, halves: np.ndarray) -> np.ndarray:
    """(E,) True where an edge's two faces traverse it in the same direction."""
    two = halves[:, 1] >= 0
    flat = faces.reshape(-1)
    return two & (flat[halves[:, 0]] == flat[np.where(two, halves[:, 1], 0)])


def cos_dihedral(normals: np.ndarray, flat: np.ndarray, edge_faces: np.ndarray,
                 flipped: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """(E,) cosine of the angle between the two face normals (1 = flat); 1 for edges with one
    face or a zero-area face, -1 for edges of three or more faces (sheets meet there: always a
    feature line, and no pair of its faces is "the" two, so face order cannot change it).
    normals (F, 3), flat (F,) zero-area, edge_faces (E, 2), flipped (E,) from
    ``winding_flipped`` (a winding flip looks like a 180-degree fold), counts (E,) faces."""
    f0, f1 = edge_faces[:, 0], edge_faces[:, 1]
    two = f1 >= 0
    g0, g1 = f0[two], f1[two]
    a, b = normals[g0], normals[g1]
    c = a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1] + a[:, 2] * b[:, 2]
    c = np.where(flipped[two], -c, c)
    cos = np.ones(len(edge_faces))
    cos[two] = np.where(flat[g0] | flat[g1], 1.0, np.clip(c, -1.0, 1.0))
    cos[counts > 2] = -1.0
    return cos


class _Assembly:
    """Joins cleaned objects into global arrays, filling each object's slice on the threads
    that cleaned it: areas, edge table, dihedral cosines, vertex normal sums. (Face normals and
    edge faces are made per object for the dihedral angles but not kept: most renders need them
    for a few faces only, see ``normals_of`` and ``faces_of_edges``.)"""

    def __init__(self, cleaned: list, area_epsilon: float):
        self.cleaned, self.eps = cleaned, area_epsilon
        self._memo: dict[int, tuple] = {}
        nv = [len(c.vertices) for c in cleaned]
        nf = [len(c.faces) for c in cleaned]
        ne = [len(c.table[0]) for c in cleaned]
        self.v_off, self.f_off, self.e_off = (np.concatenate([[0], np.cumsum(n)]).astype(int) for n in (nv, nf, ne))
        V, F, E = self.v_off[-1], self.f_off[-1], self.e_off[-1]
        self.faces = np.empty((F, 3), np.int64)
        self.areas = np.empty(F)
        self.edges = np.empty((E, 2), np.int64)
        self.face_edges = np.empty((F, 3), np.int64)
        self.counts = np.empty(E, np.int64)
        self.halves = np.empty((E, 2), np.int64)
        self.flipped = np.empty(E, bool)
        self.cos = np.empty(E)
        self.vertex_sums = np.empty((V, 3))

    def fill(self, i: int) -> None:
        c = self.cleaned[i]
        v, f, cross = c.vertices, c.faces, c.cross
        edges, face_edges, counts, halves = c.table
        fs, es, vs = (slice(o[i], o[i + 1]) for o in (self.f_off, self.e_off, self.v_off))
        np.add(f, self.v_off[i], out=self.faces[fs])
        np.add(edges, self.v_off[i], out=self.edges[es])
        np.add(face_edges, self.e_off[i], out=self.face_edges[fs])
        self.counts[es] = counts
        out = self.halves[es]
        np.add(halves, 3 * self.f_off[i], out=out)
        out[halves < 0] = -1
        edge_faces, flipped = self._topology(c)
        self.flipped[es] = flipped
        areas = self.areas[fs]
        np.multiply(row_norm(cross), 0.5, out=areas)
        self.cos[es] = cos_dihedral(unit_normals(cross, self.eps), areas <= self.eps, edge_faces, flipped,
                                   counts)
        self.vertex_sums[vs] = np.stack([sum(np.bincount(f[:, k], weights=cross[:, c], minlength=len(v))
                                             for k in range(3)) for c in range(3)], axis=1)

    def _topology(self, c: _Cleaned) -> tuple[np.ndarray, np.ndarray]:
        """Local edge faces (E, 2) and winding flips (E,) of an object; shared by its copies."""
        key = id(c.table)
        hit = self._memo.get(key)
        if hit is None:
            halves = c.table[3]
            hit = self._memo[key] = (np.where(halves >= 0, halves // 3, -1), winding_flipped(c.faces, halves))
        return hit


def crease_cos_limit(angle_deg: float) -> float:
    """Cosine below which a dihedral angle counts as at least ``angle_deg``: inclusive, so a
    12-sided prism's exact 30-degree edges are creases at 30 whatever the rounding."""
    return float(np.cos(np.radians(angle_deg) - 1e-9))


@dataclass
class Assembly:
    """What joining the cleaned objects recorded (None on a mesh made another way):
    vertex_normal_sums (V, 3) area-weighted face normals summed per vertex; vertex_offsets
    (n_obj + 1,) each object's vertex range; bounds (n_obj, 2, 3) each object's box; copy_of
    (n_obj,) the first object whose cleaned faces each one shares (itself if none)."""

    vertex_normal_sums: np.ndarray
    vertex_offsets: np.ndarray
    bounds: np.ndarray
    copy_of: list[int]


@dataclass
class Derived:
    """View-independent stage results kept on a mesh, shared by every view and frame of it,
    each keyed by the parameters it depends on (the crease angle, the line kinds)."""

    corner_normals: dict = field(default_factory=dict)
    crease_edges: dict = field(default_factory=dict)
    curvature: dict = field(default_factory=dict)
    ridges_valleys: dict = field(default_factory=dict)
    sections: dict = field(default_factory=dict)   # the cut mesh by plane list


@dataclass
class ViewMemo:
    """The last view's per-face and per-corner view tests, (view key, value) or None: stages of
    one view ask for them several times, and a frame sequence keeps only the latest."""

    corner_view_dot: tuple | None = None
    face_front: tuple | None = None


@dataclass
class Mesh:
    """Triangle mesh, float64.

    vertices: (V, 3); faces: (F, 3) int64; face_object: (F,) int32 object index;
    object_names: one name per object; assembly: see :class:`Assembly`; derived and
    view_memo: results kept between stages and views.
    """

    vertices: np.ndarray
    faces: np.ndarray
    face_object: np.ndarray
    object_names: list[str]
    report: CleanReport = field(default_factory=CleanReport)
    assembly: Assembly | None = field(default=None, repr=False)
    derived: Derived = field(default_factory=Derived, repr=False)
    view_memo: ViewMemo = field(default_factory=ViewMemo, repr=False)
    labels: object = field(default=None, repr=False)    # mesh/labels.FaceLabels: materials, groups
    section: object = field(default=None, repr=False)   # mesh/section.SectionCut: planes, cap faces

    def derive(self, vertices: np.ndarray, faces: np.ndarray, parent: np.ndarray,
               face_cap: np.ndarray | None = None) -> "Mesh":
        """A mesh made from this one's faces (refined, cut): ``parent`` (F',) is the face of
        this mesh each new face comes from, and gives it its object, material, group and cap
        label (``face_cap`` (F',) overrides the last: the caps a cut adds)."""
        out = Mesh(vertices, faces, self.face_object[parent], self.object_names, self.report)
        if self.labels is not None:
            out.labels = self.labels.take(parent)
        if self.section is not None:
            out.section = self.section.take(parent, face_cap)
        return out

    @classmethod
    def from_objects(cls, objects: list[RawObject]) -> "Mesh":
        """Clean every object and join them. Objects are processed on two threads (numpy
        releases the GIL in its sorts), and their view-independent per-face and per-edge
        arrays are made there too, straight into the joined arrays."""
        pool = None
        if len(objects) > 1:
            from concurrent.futures import ThreadPoolExecutor
            pool = ThreadPoolExecutor(max_workers=2)
        run = pool.map if pool else map
        try:
            repeat_of = _repeats(objects)
            firsts = [i for i, j in enumerate(repeat_of) if i == j]
            cleaned = [None] * len(objects)
            for i, c in zip(firsts, run(_clean_object, [objects[i] for i in firsts])):
                cleaned[i] = c
            others = [i for i, j in enumerate(repeat_of) if i != j]
            for i, c in zip(others, run(lambda i: _clean_object(objects[i], cleaned[repeat_of[i]]), others)):
                cleaned[i] = c
            report = CleanReport()
            for part in (c.report for c in cleaned):
                for name in ("welded", "degenerate_dropped", "near_degenerate_dropped", "sliver_vertices_merged",
                             "t_junctions_split", "duplicate_faces_dropped", "unreferenced_dropped",
                             "faces_reoriented"):
                    setattr(report, name, getattr(report, name) + getattr(part, name))
            boxes = np.array([[c.vertices.min(0), c.vertices.max(0)] if len(c.vertices) else
                              [np.full(3, np.inf), np.full(3, -np.inf)] for c in cleaned]).reshape(-1, 2, 3)
            if any(len(c.vertices) for c in cleaned):
                lo, hi = boxes[:, 0].min(axis=0), boxes[:, 1].max(axis=0)
                diagonal = float(np.linalg.norm(hi - lo)) or 1.0
            else:
                lo = hi = np.zeros(3)
                diagonal = 1.0
            joined = _Assembly(cleaned, (diagonal * 1e-12) ** 2)
            list(run(joined.fill, range(len(cleaned))))
        finally:
            if pool:
                pool.shutdown()
        vertices = np.concatenate([c.vertices for c in cleaned]) if cleaned else np.zeros((0, 3))
        owner = np.repeat(np.arange(len(cleaned), dtype=np.int32), np.diff(joined.f_off))
        mesh = cls(vertices, joined.faces, owner, [o.name for o in objects], report)
        d = mesh.__dict__  # the cached properties, already computed
        d["bounds"] = np.stack([lo, hi])  # zeros when no face is left
        d["face_areas"] = joined.areas
        d["_edge_table"] = (joined.edges, joined.face_edges, joined.counts, joined.halves)
        d["_winding_flipped"], d["edge_cos_dihedral"] = joined.flipped, joined.cos
        # objects whose cleaned faces are another's (copies): their view-independent results
        # can start from that object's (see intersections.self_intersections)
        mesh.assembly = Assembly(joined.vertex_sums, joined.v_off, boxes,
                                 [j if cleaned[i].faces is cleaned[j].faces else i for i, j in enumerate(repeat_of)])
        report.zero_area = int((mesh.face_areas <= mesh.area_epsilon).sum())
        if any(o.labels for o in objects):
            from nprcli.mesh.labels import recover
            mesh.labels = recover(objects, mesh)   # materials and groups, face by face
        return mesh

    # --- scale -------------------------------------------------------------------------
    @cached_property
    def bounds(self) -> np.ndarray:
        """(2, 3) min and max corner."""
        return np.stack([self.vertices.min(0), self.vertices.max(0)])

    @cached_property
    def diagonal(self) -> float:
        return float(np.linalg.norm(self.bounds[1] - self.bounds[0])) or 1.0

    @property
    def area_epsilon(self) -> float:
        return (self.diagonal * 1e-12) ** 2

    # --- per face ------------------------------------------------------------------------
    @cached_property
    def _face_cross(self) -> np.ndarray:
        return face_cross(self.vertices, self.faces)

    @cached_property
    def face_areas(self) -> np.ndarray:
        return 0.5 * row_norm(self._face_cross)

    @cached_property
    def face_normals(self) -> np.ndarray:
        """(F, 3) unit normals; zero rows for zero-area faces (never NaN)."""
        return unit_normals(self._face_cross, self.area_epsilon)

    def normals_of(self, faces: np.ndarray) -> np.ndarray:
        """(K, 3) unit normals of the given faces (the same bits as ``face_normals[faces]``),
        without making every face's when they are not made yet."""
        if "face_normals" in self.__dict__:
            return self.face_normals[faces]
        return unit_normals(face_cross(self.vertices, self.faces[faces]), self.area_epsilon)

    @cached_property
    def face_centers(self) -> np.ndarray:
        return self.vertices[self.faces].mean(axis=1)

    # --- edges ---------------------------------------------------------------------------
    @cached_property
    def _edge_table(self):
        """Edges, face edges, counts and half-edges (see ``_edge_table``). Meshes from
        from_objects have it already, made per object on the cleaning threads."""
        return _edge_table(self.faces, len(self.vertices))

    @property
    def edges(self) -> np.ndarray:
        """(E, 2) vertex ids, sorted within each row."""
        return self._edge_table[0]

    @property
    def face_edges(self) -> np.ndarray:
        """(F, 3) edge id of face edge k = (faces[:, k], faces[:, k+1])."""
        return self._edge_table[1]

    @property
    def edge_face_count(self) -> np.ndarray:
        return self._edge_table[2]

    @cached_property
    def edge_faces(self) -> np.ndarray:
        """(E, 2) first two adjacent faces; -1 where the edge has one face."""
        h = self._edge_table[3]
        return np.where(h >= 0, h // 3, -1)

    @property
    def edge_halfedges(self) -> np.ndarray:
        """(E, 2) half-edge ids 3*face + k of the first two faces (-1: none); face edge k runs
        from corner k to corner k+1."""
        return self._edge_table[3]

    def faces_of_edges(self, edges: np.ndarray) -> np.ndarray:
        """(K, 2) ``edge_faces[edges]``, without making every edge's when not made yet."""
        if "edge_faces" in self.__dict__:
            return self.edge_faces[edges]
        h = self.edge_halfedges[edges]
        return np.where(h >= 0, h // 3, -1)

    @cached_property
    def boundary_edges(self) -> np.ndarray:
        return np.flatnonzero(self.edge_face_count == 1)

    @cached_property
    def nonmanifold_edges(self) -> np.ndarray:
        return np.flatnonzero(self.edge_face_count > 2)

    @cached_property
    def edge_cos_dihedral(self) -> np.ndarray:
        """(E,) cosine of the angle between the two face normals (1 = flat); 1 for boundary
        edges. Where both faces traverse the edge the same way (a winding flip, which looks
        like a 180-degree fold) the sign is turned around."""
        return cos_dihedral(self.face_normals, self.face_areas <= self.area_epsilon, self.edge_faces,
                            self._winding_flipped, self.edge_face_count)

    @cached_property
    def _winding_flipped(self) -> np.ndarray:
        """(E,) True where the two faces traverse the shared edge in the same direction."""
        return winding_flipped(self.faces, self.edge_halfedges)

    def crease_edges(self, angle_deg: float, contrast: float = 0.0) -> np.ndarray:
        """Ids of two-face edges whose dihedral angle exceeds ``angle_deg``.

        With ``contrast`` > 0 an edge must also be that many times sharper than every
        non-crease edge of its two faces: a CAD crease stands out from flat neighbours, while a
        scan's noise bends its neighbours almost as much. Only the candidates' faces are looked
        at, so a smooth dense mesh costs one comparison per edge.
        """
        cos = self.edge_cos_dihedral
        cand = np.flatnonzero(cos < crease_cos_limit(angle_deg))
        if contrast <= 0 or not len(cand):
            return cand
        around = self.calm_angle(cand, angle_deg)
        return cand[np.arccos(np.clip(cos[cand], -1.0, 1.0)) >= contrast * around]

    def calm_angle(self, edges: np.ndarray, angle_deg: float) -> np.ndarray:
        """(K,) radians: the sharpest edge below ``angle_deg`` of the faces on either side of
        each edge. 0 means both faces are flat to their neighbours but across sharp edges (a
        CAD part's planar faces); a scan's faces always bend a little."""
        cos = self.edge_cos_dihedral
        limit = crease_cos_limit(angle_deg)

        def calm(faces: np.ndarray) -> np.ndarray:  # sharpest non-candidate edge of each face
            c = cos[self.face_edges[faces]]
            return np.arccos(np.clip(np.where(c < limit, 1.0, c), -1.0, 1.0)).max(axis=1)

        ef = self.faces_of_edges(edges)
        f0, f1 = ef[:, 0], ef[:, 1]
        return np.maximum(calm(f0), np.where(f1 >= 0, calm(np.maximum(f1, 0)), 0.0))

    # --- normals -------------------------------------------------------------------------
    def corner_normals(self, split_edges: np.ndarray | None = None) -> CornerNormals:
        """Unit normal at each face corner (indexes like an (F, 3, 3) array).

        Area-weighted vertex normals, but not averaged across ``split_edges`` (crease edge ids),
        boundary or non-manifold edges, so a CAD part's flat faces keep flat normals.
        """
        nf = len(self.faces)
        if split_edges is None or not len(split_edges):  # one group per vertex
            n_v = len(self.vertices)
            sums = self.assembly.vertex_normal_sums if self.assembly is not None else None
            if sums is None or len(sums) != n_v:
                fn = self._face_cross  # area-weighted
                sums = np.stack([sum(np.bincount(self.faces[:, k], weights=fn[:, c], minlength=n_v)
                                     for k in range(3)) for c in range(3)], axis=1)
            label, vertex = self.faces, np.arange(n_v)
        else:
            smooth = self.edge_face_count == 2
            smooth[split_edges] = False
            flat_label = self._corner_groups(np.flatnonzero(smooth))
            label = flat_label.reshape(nf, 3)
            n_groups = int(flat_label.max()) + 1
            sums = scatter_add(flat_label, np.repeat(self._face_cross, 3, axis=0), n_groups)
            vertex = np.zeros(n_groups, np.int64)
            vertex[flat_label] = self.faces.reshape(-1)
        length = row_norm(sums)
        ok = length > 0
        table = np.divide(sums, length[:, None], out=np.zeros_like(sums), where=ok[:, None])
        if not ok.all():  # groups with no area (all faces degenerate): some face's normal, else +z
            bad = np.flatnonzero(~ok)
            some_face = np.zeros(len(table), np.int64)
            some_face[label.reshape(-1)] = np.repeat(np.arange(nf), 3)
            fallback = self.face_normals[some_face[bad]]
            fallback[np.abs(fallback).sum(1) == 0] = (0.0, 0.0, 1.0)
            table[bad] = fallback
        return CornerNormals(table, label, vertex, per_vertex=label is self.faces)

    def _corner_groups(self, smooth_edges: np.ndarray) -> np.ndarray:
        """Label corners so that corners of one vertex joined across smooth edges share a label."""
        h = self.edge_halfedges[smooth_edges]
        flat = self.faces.reshape(-1)
        h0, h1 = h[:, 0], h[:, 1]
        nxt0, nxt1 = h0 - h0 % 3 + (h0 % 3 + 1) % 3, h1 - h1 % 3 + (h1 % 3 + 1) % 3
        same_dir = flat[h0] == flat[h1]
        a = np.concatenate([h0, nxt0])
        b = np.concatenate([np.where(same_dir, h1, nxt1), np.where(same_dir, nxt1, h1)])
        label = np.arange(3 * len(self.faces))
        while True:  # hook-and-jump union find; converges in O(log valence) rounds
            la, lb = label[a], label[b]
            m = np.minimum(la, lb)
            new = label.copy()
            np.minimum.at(new, la, m)
            np.minimum.at(new, lb, m)
            new = new[new]
            new = new[new]
            if np.array_equal(new, label):
                break
            label = new
        label = label[label]
        _, dense = np.unique(label, return_inverse=True)
        return dense.reshape(-1)

    # --- summaries -----------------------------------------------------------------------
    def component_count(self) -> int:
        """Connected components through shared edges (uses scipy; for ``npr info``)."""
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import connected_components

        e = self.edges
        n = len(self.vertices)
        graph = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n, n))
        _, labels = connected_components(graph, directed=False)
        return int(len(np.unique(labels[np.unique(self.faces)])))
