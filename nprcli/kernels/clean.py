"""Compiled mesh cleaning (``nprcli.mesh.clean``): unreferenced vertices, the weld grid, repeated
and degenerate faces, the shape test, winding flips and the orientation walk. Each wrapper
gives exactly the arrays of the numpy code it stands in for (the same float bits: the float
math is done in numpy's order of operations), in one or two passes instead of many.

Repeats are found by sorting packed keys with numpy (its sort beats any hash table here) and
one pass over the sorted keys; only when something repeats are the rows grouped, through a
hash table on the rows themselves (exact, in first-seen order).
"""

from __future__ import annotations

import math

import numba
import numpy as np

_H1, _H2 = np.uint64(0x9E3779B97F4A7C15), np.uint64(0xC2B2AE3D27D4EB4F)


# --- vertices ------------------------------------------------------------------------------
@numba.njit(cache=True, nogil=True)
def _referenced(faces, n_vertices):
    """(V,) bool: used by some face of (F, 3) faces; its count; False if an id is outside [0, V)."""
    used = np.zeros(n_vertices, np.bool_)
    count = 0
    for i in range(faces.shape[0]):
        for k in range(3):
            x = faces[i, k]
            if x < 0 or x >= n_vertices:
                return used, 0, False
            if not used[x]:
                used[x] = True
                count += 1
    return used, count, True


@numba.njit(cache=True, nogil=True)
def _renumber(vertices, faces, used, count):
    """The ``count`` vertices (U, 3) that are ``used`` (V,), in their order, and (F, 3) int64
    faces on them."""
    remap = np.empty(used.shape[0], np.int64)
    kept = np.empty((count, vertices.shape[1]), vertices.dtype)
    j = 0
    for v in range(used.shape[0]):
        if used[v]:
            remap[v] = j
            for k in range(vertices.shape[1]):
                kept[j, k] = vertices[v, k]
            j += 1
    out = np.empty((faces.shape[0], 3), np.int64)
    for i in range(faces.shape[0]):
        for k in range(3):
            out[i, k] = remap[faces[i, k]]
    return kept, out


def drop_unreferenced(vertices: np.ndarray, faces: np.ndarray):
    """(vertices (U, 3) some face uses, faces (F, 3) int64 on them, used (V,) bool or None when
    every vertex is used), or None when a face id is outside the vertices (the numpy code
    raises then). The faces come back as they are (int64) when every vertex is used."""
    faces = np.ascontiguousarray(faces)
    used, count, ok = _referenced(faces, len(vertices))
    if not ok:
        return None
    if count == len(vertices):
        return vertices, faces.astype(np.int64, copy=False), None
    kept, out = _renumber(np.ascontiguousarray(vertices), faces, used, count)
    return kept, out, used


@numba.njit(cache=True, nogil=True)
def _bounds(vertices):
    lo = vertices[0].copy()
    hi = vertices[0].copy()
    for i in range(1, vertices.shape[0]):
        for k in range(3):
            x = vertices[i, k]
            if x < lo[k]:
                lo[k] = x
            elif x > hi[k]:
                hi[k] = x
    return lo, hi


def bounds(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(3,) lowest and highest coordinates of (V, 3) finite float64 vertices, V > 0 (the values
    of ``vertices.min(0)`` and ``max(0)``; a zero's sign may differ, which no caller sees)."""
    return _bounds(np.ascontiguousarray(vertices))


# --- repeats -------------------------------------------------------------------------------
@numba.njit(cache=True, nogil=True)
def _mix(h):
    """A uint64 hash of three uint64s' ``_row_hash``, bits folded for table slots."""
    return h ^ (h >> np.uint64(29))


@numba.njit(cache=True, nogil=True)
def _row_hash(a, b, c):
    return (np.uint64(a) * _H1 ^ np.uint64(b)) * _H2 ^ np.uint64(c)


@numba.njit(cache=True, nogil=True)
def _table_size(n):
    """A power of two of at least 3/2 n slots (linear probing stays short)."""
    size = 16
    while 2 * size < 3 * n:
        size *= 2
    return size


@numba.njit(cache=True, nogil=True)
def _repeated(sorted_keys):
    """Of sorted (N,) uint64 keys: (D,) the distinct ones that occur more than once, and how
    many of the N are one of those."""
    n = sorted_keys.shape[0]
    out = np.empty(n // 2, np.uint64)
    d = 0
    members = 0
    i = 0
    while i < n:
        j = i + 1
        while j < n and sorted_keys[j] == sorted_keys[i]:
            j += 1
        if j - i > 1:
            out[d] = sorted_keys[i]
            d += 1
            members += j - i
        i = j
    return out[:d].copy(), members


@numba.njit(cache=True, nogil=True)
def _key_set(keys):
    """Open-addressing set of (D,) distinct uint64 keys: (slots, occupied)."""
    size = _table_size(keys.shape[0])
    slots = np.zeros(size, np.uint64)
    full = np.zeros(size, np.bool_)
    mask = np.uint64(size - 1)
    for i in range(keys.shape[0]):
        s = _mix(keys[i]) & mask
        while full[s]:
            s = (s + np.uint64(1)) & mask
        slots[s] = keys[i]
        full[s] = True
    return slots, full


@numba.njit(cache=True, nogil=True)
def _in_set(slots, full, key):
    mask = np.uint64(slots.shape[0] - 1)
    s = _mix(key) & mask
    while full[s]:
        if slots[s] == key:
            return True
        s = (s + np.uint64(1)) & mask
    return False


@numba.njit(cache=True, nogil=True)
def _first_rows(rows, keys, repeated, members):
    """Exact grouping of (N, 3) int64 rows whose (N,) uint64 keys (equal rows: equal keys) are
    ``repeated`` (D,) keys (``members`` rows); every other row is alone. Returns (N,) the group
    of each row, groups numbered in first-seen order, and (G,) the first row of each group."""
    n = rows.shape[0]
    everyone = 2 * members > n           # most rows repeat (a triangle soup): skip the key set
    if everyone:
        members = n
        repeated = repeated[:0]
    rep_slots, rep_full = _key_set(repeated)
    size = _table_size(members)
    mask = np.uint64(size - 1)
    slot_row = np.full(size, -1, np.int64)   # the group's first row
    slot_group = np.empty(size, np.int64)
    group = np.empty(n, np.int64)
    first = np.empty(n, np.int64)
    g = 0
    for i in range(n):
        if everyone or _in_set(rep_slots, rep_full, keys[i]):
            a, b, c = rows[i, 0], rows[i, 1], rows[i, 2]
            s = _mix(_row_hash(a, b, c)) & mask
            while True:
                j = slot_row[s]
                if j < 0:
                    slot_row[s] = i
                    slot_group[s] = g
                    break
                if rows[j, 0] == a and rows[j, 1] == b and rows[j, 2] == c:
                    break
                s = (s + np.uint64(1)) & mask
            if slot_row[s] != i:
                group[i] = slot_group[s]
                continue
        group[i] = g
        first[g] = i
        g += 1
    return group, first[:g].copy()


# --- welding -------------------------------------------------------------------------------
@numba.njit(cache=True, nogil=True)
def _grid_cells(vertices, lo, cell):
    """(V, 3) int64 weld grid cells round((v - lo) / cell) and (V,) uint64 ``_row_hash`` of each."""
    n = vertices.shape[0]
    q = np.empty((n, 3), np.int64)
    out = np.empty(n, np.uint64)
    for i in range(n):
        for k in range(3):
            q[i, k] = np.int64(np.rint((vertices[i, k] - lo[k]) / cell))
        out[i] = _row_hash(q[i, 0], q[i, 1], q[i, 2])
    return q, out


@numba.njit(cache=True, nogil=True)
def _take_rows(table, faces):
    """(F, 3) int64 table[faces]."""
    out = np.empty((faces.shape[0], 3), np.int64)
    for i in range(faces.shape[0]):
        for k in range(3):
            out[i, k] = table[faces[i, k]]
    return out


def weld(vertices: np.ndarray, faces: np.ndarray, lo: np.ndarray, cell: float):
    """``clean._weld`` with the grid cell ``diag * WELD_RELATIVE``: (vertices, faces, merged)."""
    vertices = np.ascontiguousarray(vertices)
    q, h = _grid_cells(vertices, np.ascontiguousarray(lo, np.float64), cell)
    hs = np.sort(h)
    repeated, members = _repeated(hs)
    del hs
    if not len(repeated):
        return vertices, faces, 0
    group, first = _first_rows(q, h, repeated, members)
    if len(first) == len(vertices):  # hashes collided, cells did not: nothing to merge
        return vertices, faces, 0
    return vertices[first], _take_rows(group, np.ascontiguousarray(faces)), len(vertices) - len(first)


# --- faces ---------------------------------------------------------------------------------
@numba.njit(cache=True, nogil=True)
def count_degenerate(faces):
    """How many of (F, 3) faces repeat a vertex."""
    n = 0
    for i in range(faces.shape[0]):
        a, b, c = faces[i, 0], faces[i, 1], faces[i, 2]
        if a == b or b == c or a == c:
            n += 1
    return n


@numba.njit(cache=True, nogil=True)
def _sorted_faces(faces, n, packed):
    """(F, 3) each face's vertex ids ascending, and (F,) uint64 keys of them: (lowest * n +
    middle) * n + highest when ``packed`` (exact), else their ``_row_hash``."""
    out = np.empty((faces.shape[0], 3), np.int64)
    keys = np.empty(faces.shape[0], np.uint64)
    for i in range(faces.shape[0]):
        a, b, c = faces[i, 0], faces[i, 1], faces[i, 2]
        lo = min(min(a, b), c)
        hi = max(max(a, b), c)
        mid = a + b + c - lo - hi
        out[i, 0], out[i, 1], out[i, 2] = lo, mid, hi
        keys[i] = np.uint64((lo * n + mid) * n + hi) if packed else _row_hash(lo, mid, hi)
    return out, keys


def distinct_faces(faces: np.ndarray, n_vertices: int) -> np.ndarray:
    """``clean._distinct_faces``: (D,) ascending ids of the first of each set of (F, 3) faces
    on the same three vertices (0..F-1 when none repeats)."""
    n = n_vertices + 1
    rows, keys = _sorted_faces(np.ascontiguousarray(faces, dtype=np.int64), n, n ** 3 < 2 ** 62)
    repeated, members = _repeated(np.sort(keys))
    if not len(repeated):
        return np.arange(len(faces))
    _, first = _first_rows(rows, keys, repeated, members)
    return first


@numba.njit(cache=True, nogil=True)
def _shape(vertices, faces, ratio, point2, cross, bad):
    """Fills ``cross`` (F, 3) and ``bad`` (F,) as ``clean._shape``; returns whether any is bad.
    Every product and sum in numpy's order (no fused multiply-add: the same bits)."""
    any_bad = False
    for i in range(faces.shape[0]):
        a, b, c = faces[i, 0], faces[i, 1], faces[i, 2]
        p0x, p0y, p0z = vertices[a, 0], vertices[a, 1], vertices[a, 2]
        e1x, e1y, e1z = vertices[b, 0] - p0x, vertices[b, 1] - p0y, vertices[b, 2] - p0z
        e2x, e2y, e2z = vertices[c, 0] - p0x, vertices[c, 1] - p0y, vertices[c, 2] - p0z
        cx = e1y * e2z - e1z * e2y
        cy = e1z * e2x - e1x * e2z
        cz = e1x * e2y - e1y * e2x
        cross[i, 0], cross[i, 1], cross[i, 2] = cx, cy, cz
        l1 = e1x * e1x + e1y * e1y + e1z * e1z
        l2 = e2x * e2x + e2y * e2y + e2z * e2z
        l3 = l1 + l2 - 2.0 * (e1x * e2x + e1y * e2y + e1z * e2z)
        longest = max(max(l1, l2), l3)
        t = ratio * longest
        is_bad = (cx * cx + cy * cy + cz * cz < t * t) or (longest < point2)
        bad[i] = is_bad
        any_bad |= is_bad
    return any_bad


def shape(vertices: np.ndarray, faces: np.ndarray, ratio: float, point: float):
    """``clean._shape`` for float64 vertices: (cross (F, 3), bad (F,), whether any is bad)."""
    cross = np.empty((len(faces), 3), np.float64)
    bad = np.empty(len(faces), np.bool_)
    any_bad = _shape(np.ascontiguousarray(vertices), np.ascontiguousarray(faces, dtype=np.int64),
                     ratio, point * point, cross, bad)
    return cross, bad, any_bad


# --- winding -------------------------------------------------------------------------------
@numba.njit(cache=True, nogil=True)
def _winding_flipped(flat, halves):
    out = np.empty(halves.shape[0], np.bool_)
    for e in range(halves.shape[0]):
        h1 = halves[e, 1]
        out[e] = h1 >= 0 and flat[halves[e, 0]] == flat[h1]
    return out


def winding_flipped(faces: np.ndarray, halves: np.ndarray) -> np.ndarray:
    """``topology.winding_flipped``: (E,) True where an edge's two faces run it the same way."""
    return _winding_flipped(np.ascontiguousarray(faces).reshape(-1), np.ascontiguousarray(halves))


@numba.njit(cache=True, nogil=True)
def any_flipped_pair(flipped, counts):
    """Whether some edge of two faces (``counts`` (E,)) is ``flipped`` (E,)."""
    for e in range(flipped.shape[0]):
        if flipped[e] and counts[e] == 2:
            return True
    return False


@numba.njit(cache=True, nogil=True)
def _links(f0, f1, same, nf):
    """Face adjacency (CSR) of the links f0[i] - f1[i] both ways, in the order of a stable sort
    of the concatenated sources [f0, f1]: (start (F+1,), neighbour, parity int8)."""
    p = f0.shape[0]
    start = np.zeros(nf + 1, np.int64)
    for i in range(p):
        start[f0[i] + 1] += 1
        start[f1[i] + 1] += 1
    for f in range(nf):
        start[f + 1] += start[f]
    fill = start[:-1].copy()
    dst = np.empty(2 * p, np.int64)
    par = np.empty(2 * p, np.int8)
    for i in range(p):
        j = fill[f0[i]]
        fill[f0[i]] = j + 1
        dst[j], par[j] = f1[i], same[i]
    for i in range(p):
        j = fill[f1[i]]
        fill[f1[i]] = j + 1
        dst[j], par[j] = f0[i], same[i]
    return start, dst, par


@numba.njit(cache=True, nogil=True)
def _walk(start, dst, par, nf):
    """Breadth-first sign (+1 keep, -1 flip) and patch of every face, exactly as the walk in
    ``clean.orient_faces``: (sign (F,) int8, patch (F,) int64, number of patches)."""
    sign = np.zeros(nf, np.int8)
    patch = np.full(nf, -1, np.int64)
    queue = np.empty(nf, np.int64)   # every face is queued once: one array serves every seed
    head = tail = 0
    n_patch = 0
    for seed in range(nf):
        if sign[seed]:
            continue
        sign[seed], patch[seed] = 1, n_patch
        queue[tail] = seed
        tail += 1
        while head < tail:
            f = queue[head]
            head += 1
            for k in range(start[f], start[f + 1]):
                g = dst[k]
                if not sign[g]:
                    sign[g] = -sign[f] if par[k] else sign[f]
                    patch[g] = n_patch
                    queue[tail] = g
                    tail += 1
        n_patch += 1
    return sign, patch, n_patch


def orient_walk(f0: np.ndarray, f1: np.ndarray, same: np.ndarray, nf: int):
    """The walk of ``clean.orient_faces`` over links (P,) f0 - f1 of parity ``same`` (P,):
    (sign (F,) int8, patch (F,) int64, number of patches)."""
    start, dst, par = _links(np.ascontiguousarray(f0, dtype=np.int64), np.ascontiguousarray(f1, dtype=np.int64),
                             np.ascontiguousarray(same, dtype=np.int8), nf)
    return _walk(start, dst, par, nf)


@numba.njit(cache=True, nogil=True)
def check_arrays(vertices, faces, max_coord):
    """(all coordinates finite, none beyond ±max_coord, every face index in range): the
    three tests of ``load._validate`` in one pass over each array."""
    finite = in_range = True
    for i in range(vertices.shape[0]):
        for c in range(3):
            x = vertices[i, c]
            if not math.isfinite(x):
                finite = False
            elif abs(x) > max_coord:
                in_range = False
    n = vertices.shape[0]
    indices = True
    for f in range(faces.shape[0]):
        for k in range(3):
            if faces[f, k] < 0 or faces[f, k] >= n:
                indices = False
    return finite, in_range, indices
