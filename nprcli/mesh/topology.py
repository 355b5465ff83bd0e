"""Per-face and per-edge arrays of a triangle mesh: edge cross products and normals, edge
tables (made whole, or carried over from the mesh a refinement split), winding flips and
dihedral cosines.

A half-edge h = 3 * face + k runs from corner k to corner k + 1 of its face. Edges are the
distinct vertex pairs (lower id first) in ascending (lower, upper) order; the "first two
faces" of an edge are its two lowest half-edges, so every table is a function of the faces
alone.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from nprcli import jit

# --- faces ---------------------------------------------------------------------------------
CHUNK = 1 << 19  # faces per block of face_cross and the cleaning's shape test: bounded temporaries


def vertex_columns(vertices: np.ndarray, n_faces: int):
    """The three coordinate columns to gather ``n_faces`` faces' corners from: contiguous copies
    for many faces (about twice as fast as gathering (F, 3) rows), strided views for a few (so
    a handful of faces never copies every vertex)."""
    return vertices.T.copy() if 3 * n_faces >= len(vertices) else vertices.T


def _edge_vectors(cols, faces: np.ndarray) -> tuple[list, list]:
    """Edge vectors p1 - p0 and p2 - p0 of every face, each as three (F,) coordinate columns,
    from ``vertex_columns``."""
    corners = faces.T.copy()
    p0 = [c[corners[0]] for c in cols]
    return [c[corners[1]] - q for c, q in zip(cols, p0)], [c[corners[2]] - q for c, q in zip(cols, p0)]


def _cross(e1: list, e2: list, out: np.ndarray | None = None) -> np.ndarray:
    """(F, 3) cross products of edge vectors given as coordinate columns."""
    if out is None:
        out = np.empty((len(e1[0]), 3), e1[0].dtype)
    out[:, 0] = e1[1] * e2[2] - e1[2] * e2[1]
    out[:, 1] = e1[2] * e2[0] - e1[0] * e2[2]
    out[:, 2] = e1[0] * e2[1] - e1[1] * e2[0]
    return out


def face_cross(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(F, 3) edge cross products (p1 - p0) x (p2 - p0): twice the area, along the normal
    (the same bits as np.cross, without its temporaries; made CHUNK faces at a time)."""
    cols = vertex_columns(vertices, len(faces))
    out = np.empty((len(faces), 3), vertices.dtype)
    for s in range(0, len(faces), CHUNK):
        _cross(*_edge_vectors(cols, faces[s:s + CHUNK]), out=out[s:s + CHUNK])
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


def unit_normal_columns(cross: np.ndarray, area_epsilon: float) -> list[np.ndarray]:
    """``unit_normals(cross, area_epsilon)`` as three contiguous (F,) columns (no (F, 3)
    temporary; the same bits)."""
    length = row_norm(cross)
    ok = length > 2 * area_epsilon
    cols = []
    for k in range(3):
        col = np.zeros(len(cross))
        np.divide(cross[:, k], length, out=col, where=ok)
        cols.append(col)
    return cols


def scatter_add(index: np.ndarray, values: np.ndarray, n: int) -> np.ndarray:
    """(n, K) sums of (M, K) values by index — np.add.at, but through bincount (~10x faster)."""
    out = np.empty((n, values.shape[1]))
    for k in range(values.shape[1]):
        out[:, k] = np.bincount(index, weights=values[:, k], minlength=n)
    return out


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


# --- sorting -------------------------------------------------------------------------------
SORT_BITS = 64  # key bits + index bits that fit one uint64 (lowered by tests to try the parts)


def stable_order(keys: np.ndarray, key_max: int) -> tuple[np.ndarray, np.ndarray]:
    """(order, keys[order]) with order = ``np.argsort(keys, kind="stable")`` for (N,) int64
    keys in [0, key_max]. Each key is shifted up and its index put in the bits below, so one
    plain sort of distinct uint64s gives the stable order (numpy's stable argsort of int64 is
    several times slower). Keys too wide for that are sorted in parts of equal top bits (the
    parts found by a radix sort, which is stable)."""
    n = len(keys)
    ib = max(int(n - 1).bit_length(), 1)
    kb = int(key_max).bit_length()
    extra = kb + ib - SORT_BITS
    if extra <= 0:
        return _packed_order(keys, ib, 0)
    if extra > 16:
        order = np.argsort(keys, kind="stable")
        return order, keys[order]
    shift = kb - extra
    part = (keys >> shift).astype(np.uint16)
    by_part = np.argsort(part, kind="stable")           # radix sort: ids ascending within a part
    cuts = np.searchsorted(part[by_part], np.arange((1 << extra) + 1), "left")
    orders, sorted_keys = [], []
    for p in range(1 << extra):
        ids = by_part[cuts[p]:cuts[p + 1]]
        if len(ids):
            o, k = _packed_order(keys[ids] - (p << shift), ib, p << shift, ids)
            orders.append(o)
            sorted_keys.append(k)
    if not orders:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    return np.concatenate(orders), np.concatenate(sorted_keys)


def _packed_order(keys: np.ndarray, ib: int, base: int, ids: np.ndarray | None = None):
    """(ids[order], keys[order] + base) for keys below 2 ** (SORT_BITS - ib); ids default to
    0..N-1, each below 2 ** ib."""
    packed = keys.astype(np.uint64)
    packed <<= np.uint64(ib)
    packed |= np.arange(len(keys), dtype=np.uint64) if ids is None else ids.astype(np.uint64)
    packed.sort()
    order = (packed & np.uint64((1 << ib) - 1)).view(np.int64)
    packed >>= np.uint64(ib)
    sorted_keys = packed.view(np.int64)
    if base:
        sorted_keys += base
    return order, sorted_keys


# --- edges ---------------------------------------------------------------------------------
class EdgeTable(NamedTuple):
    """edges (E, 2) int64 vertex ids, lower first, rows ascending; face_edges (F, 3) int64 edge
    of half-edge 3 * face + k; counts (E,) int32 faces on each edge; halves (E, 2) the edge's
    first two half-edges (-1 where it has one), int32 (int64 past 2**31 half-edges). Vertex
    and edge ids stay int64: callers make keys like ``edge * n_faces + face`` from them."""

    edges: np.ndarray
    face_edges: np.ndarray
    counts: np.ndarray
    halves: np.ndarray


def edge_table(faces: np.ndarray, n_vertices: int) -> EdgeTable:
    """The edge table of (F, 3) int64 faces on ``n_vertices`` vertices."""
    k = _kernels(len(faces))
    if k is not None:
        return EdgeTable(*k.edge_table(faces, n_vertices, half_dtype(len(faces))))
    faces = faces.astype(np.int64, copy=False)
    a = faces.reshape(-1)
    b = np.roll(faces, -1, axis=1).reshape(-1)          # corner k + 1
    key = np.minimum(a, b)
    np.maximum(a, b, out=b)
    key *= n_vertices + 1
    key += b
    del b
    order, sk = stable_order(key, n_vertices * (n_vertices + 1))
    del key
    edges, inverse, counts, halves = _table_from_sorted(order, sk, n_vertices, half_dtype(len(faces)))
    return EdgeTable(edges, inverse.reshape(-1, 3), counts, halves)


def half_dtype(n_faces: int):
    """The dtype of half-edge ids of ``n_faces`` faces: int32 while they fit."""
    return np.int32 if 3 * n_faces < 2 ** 31 else np.int64


def _table_from_sorted(order: np.ndarray, sk: np.ndarray, n_vertices: int, halves_dtype=np.int64) -> tuple:
    """(edges (E, 2), edge of each half-edge (H,), counts (E,) int32, first two half-edges
    (E, 2)) of half-edges 0..H-1 from their stable order by key and their sorted keys (lower *
    (n_vertices + 1) + upper)."""
    new = np.empty(len(sk), bool)
    if len(sk):
        new[0] = True
        np.not_equal(sk[1:], sk[:-1], out=new[1:])
    start = np.flatnonzero(new)
    del new
    counts = np.diff(start, append=len(sk)).astype(np.int32)
    edges = np.empty((len(start), 2), np.int64)
    np.divmod(sk[start], n_vertices + 1, out=(edges[:, 0], edges[:, 1]))
    inverse = np.empty(len(order), np.int64)
    inverse[order] = np.repeat(np.arange(len(start)), counts)
    halves = np.empty((len(start), 2), halves_dtype)
    halves[:, 0] = order[start]
    second = order[np.minimum(start + 1, max(len(order) - 1, 0))]
    halves[:, 1] = np.where(counts >= 2, second, -1)
    return edges, inverse, counts, halves


class Carried(NamedTuple):
    """What :func:`refined_edge_table` found besides the table: ``edge_map`` (E,) each parent
    edge's id in the new table (-1: gone); ``dropped`` the parent edges not carried over as
    they were (both ends on a changed face; ascending); ``local`` the ascending new ids of the
    edges made again."""

    edge_map: np.ndarray
    dropped: np.ndarray
    local: np.ndarray


def refined_edge_table(parent: EdgeTable, parent_faces: np.ndarray, keep: np.ndarray, faces: np.ndarray,
                       n_vertices: int) -> tuple[EdgeTable, Carried]:
    """``edge_table(faces, n_vertices)``, from the parent mesh's table, for faces (F', 3) whose
    first rows are ``parent_faces[keep]`` (keep: (F,) bool) in their order, the rest new, on the
    parent's vertices (same ids) and new ones after them.

    Edges with both ends on a vertex of a removed or a new face are made again from the faces
    on them (kept faces with two such vertices, and the new faces): every face of such an edge
    is among those. Every other edge has only kept faces, whose order the new ids keep, so its
    count and first two half-edges carry over, renumbered; those rows are block-copied."""
    nk = int(keep.sum())
    removed = np.flatnonzero(~keep)
    at = np.zeros(n_vertices, bool)
    at[parent_faces[removed].reshape(-1)] = True
    at[faces[nk:].reshape(-1)] = True
    k = _kernels(len(faces))
    # the half-edges to tally again: of kept faces with two marked corners, and of new faces
    if k is not None:
        near = k.kept_near(faces, nk, at)
    else:
        m0, m1, m2 = (at[faces[:nk, j]] for j in range(3))
        near = np.flatnonzero((m0 & m1) | (m2 & (m0 | m1)))
    rows = np.concatenate([near, np.arange(nk, len(faces))])
    a = faces[rows]
    b = np.roll(a, -1, axis=1)
    half = (3 * rows[:, None] + np.arange(3)).reshape(-1)   # ascending
    a, b = a.reshape(-1), b.reshape(-1)
    inside = at[a] & at[b]
    half, a, b = half[inside], a[inside], b[inside]
    n1 = n_vertices + 1
    key = np.minimum(a, b) * n1 + np.maximum(a, b)
    order = np.argsort(key, kind="stable")
    l_edges, l_inverse, l_counts, l_halves = _table_from_sorted(order, key[order], n_vertices)
    lk = l_edges[:, 0] * n1 + l_edges[:, 1]
    l_halves = np.where(l_halves >= 0, half[np.maximum(l_halves, 0)], -1)       # local positions -> half-edges
    # parent edges made again: those of removed faces, and of kept faces' tallied half-edges
    near_old = np.flatnonzero(keep)[near]
    near_inside = inside[:3 * len(near)].reshape(-1, 3)
    dropped = np.unique(np.concatenate([parent.face_edges[removed].reshape(-1),
                                        parent.face_edges[near_old][near_inside]]))
    # merge: the parent edges left keep their order; the local ones go in by (lower, upper)
    pe = parent.edges
    insert_at = _rows_below(pe, l_edges)                   # parent edges below each local one
    local_ids = np.arange(len(lk)) + (insert_at - np.searchsorted(dropped, insert_at))
    # new id of parent edge i = i - (dropped below i) + (local edges below i)
    if k is not None:
        edge_map = k.edge_map(len(pe), insert_at, dropped)
    else:
        shift = np.bincount(insert_at, minlength=len(pe) + 1)
        shift[dropped + 1] -= 1
        edge_map = np.cumsum(shift[:-1])
        del shift
        edge_map += np.arange(len(pe))
        edge_map[dropped] = -1                             # gone, unless made again locally
    if len(lk) and len(dropped):
        dk = pe[dropped, 0] * n1 + pe[dropped, 1]
        found = np.minimum(np.searchsorted(lk, dk), len(lk) - 1)
        again = lk[found] == dk
        edge_map[dropped[again]] = local_ids[found[again]]
    edges = splice(pe, dropped, local_ids, l_edges)
    counts = splice(parent.counts, dropped, local_ids, l_counts)
    halves = splice(parent.halves.astype(half_dtype(len(faces)), copy=False), dropped, local_ids,
                    np.full_like(l_halves, -1))
    if len(removed) and k is not None:
        k.shift_halves(halves, removed)
    elif len(removed):                                     # carried half-edges: 3 per removed face before theirs
        shift3 = np.cumsum(~keep)
        shift3 *= 3
        unset = halves < 0
        halves -= shift3[halves // 3]
        np.copyto(halves, -1, where=unset)
    halves[local_ids] = l_halves
    face_edges = np.empty((len(faces), 3), np.int64)
    if k is not None:
        k.kept_face_edges(parent.face_edges, removed, edge_map, face_edges)
    else:
        kept_fe = splice(parent.face_edges, removed)
        np.take(edge_map, kept_fe, out=face_edges[:nk], mode="clip")
        del kept_fe
    new_half = half >= 3 * nk
    face_edges.reshape(-1)[half[new_half]] = local_ids[l_inverse[new_half]]
    return EdgeTable(edges, face_edges, counts, halves), Carried(edge_map, dropped, local_ids)


def _rows_below(sorted_rows: np.ndarray, queries: np.ndarray) -> np.ndarray:
    """(Q,) how many rows of (E, 2) lexicographically ascending rows are below each (Q, 2)
    query: a binary search for all queries at once, reading only the rows it probes."""
    lo = np.zeros(len(queries), np.int64)
    hi = np.full(len(queries), len(sorted_rows), np.int64)
    q0, q1 = queries[:, 0], queries[:, 1]
    while True:
        open_ = lo < hi
        if not open_.any():
            return lo
        mid = (lo + hi) // 2
        probe = sorted_rows[np.minimum(mid, len(sorted_rows) - 1)]
        below = (probe[:, 0] < q0) | ((probe[:, 0] == q0) & (probe[:, 1] < q1))
        lo = np.where(open_ & below, mid + 1, lo)
        hi = np.where(open_ & ~below, mid, hi)


BLOCKS = 2048  # splice by block copies when there are at most this many pieces, else by masks ...
BLOCK_BYTES = 1200  # ... or at most one piece per this many bytes of the array (a block costs about
                    # 1.2 us of Python, a mask pass about 1 ns a byte: 5k-20k pieces of a 2.2M-edge table)


def _kernels(size: int):
    """The compiled topology kernels for work on ``size`` faces, or None (see nprcli.jit)."""
    return jit.kernels("topology", size)


def splice(src: np.ndarray, drop: np.ndarray, at: np.ndarray | None = None, rows: np.ndarray | None = None,
           out: np.ndarray | None = None) -> np.ndarray:
    """``src`` (N, ...) without the rows ``drop`` (ascending ids), with ``rows`` (K, ...) put
    at ``at`` (ascending positions in the result): few changes in a big array cost a memcpy
    of the rest. ``out``: where to write the result."""
    at = np.zeros(0, np.int64) if at is None else at
    n_c = len(src) - len(drop)
    if out is None:
        out = np.empty((n_c + len(at),) + src.shape[1:], src.dtype)
    many = len(drop) + len(at) > max(BLOCKS, src.nbytes // BLOCK_BYTES)
    k = _kernels(len(src)) if many and len(src) and len(out) and src.flags.c_contiguous and out.flags.c_contiguous \
        else None
    if k is not None:   # one pass of row runs, on the rows' bytes
        k.splice_rows(src.reshape(len(src), -1).view(np.uint8), np.asarray(drop, np.int64),
                      np.asarray(at, np.int64), out.reshape(len(out), -1).view(np.uint8))
    elif many:
        kept = np.ones(len(src), bool)
        kept[drop] = False
        slot = np.zeros(len(out), bool)
        slot[at] = True
        out[~slot] = src[kept]
    else:
        # carried row c comes from c + #(drop[k] - k <= c) and goes to c + #(at[k] - k <= c)
        ds, da = drop - np.arange(len(drop)), at - np.arange(len(at))
        cuts = np.unique(np.concatenate([[0, n_c], ds, da]))
        cuts = cuts[cuts <= n_c]
        so, do = np.searchsorted(ds, cuts, "right"), np.searchsorted(da, cuts, "right")
        for c0, c1, s, d in zip(cuts[:-1].tolist(), cuts[1:].tolist(), so.tolist(), do.tolist()):
            out[c0 + d:c1 + d] = src[c0 + s:c1 + s]
    if len(at):
        out[at] = rows
    return out


def winding_flipped(faces: np.ndarray, halves: np.ndarray) -> np.ndarray:
    """(E,) True where an edge's two faces traverse it in the same direction."""
    two = halves[:, 1] >= 0
    flat = faces.reshape(-1)
    return two & (flat[halves[:, 0]] == flat[np.where(two, halves[:, 1], 0)])


def cos_dihedral(normals, flat: np.ndarray, halves: np.ndarray, flipped: np.ndarray,
                 counts: np.ndarray) -> np.ndarray:
    """(E,) cosine of the angle between the two face normals (1 = flat); 1 for edges with one
    face or a zero-area face, -1 for edges of three or more faces (sheets meet there: always a
    feature line, and no pair of its faces is "the" two, so face order cannot change it).
    normals: (F, 3) unit normals, or their three (F,) columns; flat (F,) zero-area; halves
    (E, 2) the edges' first two half-edges; flipped (E,) from ``winding_flipped`` (a winding
    flip looks like a 180-degree fold); counts (E,) faces. The normals are gathered column by
    column (several times faster than (E, 3) rows)."""
    f0 = halves[:, 0] // 3
    two = halves[:, 1] >= 0
    f1 = np.where(two, halves[:, 1] // 3, f0)
    c = None
    for k in range(3):
        col = np.ascontiguousarray(normals[k] if isinstance(normals, (list, tuple)) else normals[:, k])
        term = col[f0]
        term *= col[f1]
        c = term if c is None else np.add(c, term, out=c)
    np.negative(c, out=c, where=flipped)
    np.clip(c, -1.0, 1.0, out=c)
    plain = flat[f0]
    plain |= flat[f1]
    np.logical_not(plain, out=plain)
    plain &= two
    cos = np.where(plain, c, 1.0)
    cos[counts > 2] = -1.0
    return cos
