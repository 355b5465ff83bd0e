"""Kernels of the intersection search (``nprcli.lines.broad_phase``, ``nprcli.lines.intersections``).

``box_keys`` and ``merged_entries`` make a level's grid entries sorted (the numpy code makes
them axis by axis, slot by slot, and sorts them): numpy sorts the boxes by their first
entry's key, and the entries come from a merge of the boxes' runs in that order, so no array
of all the unsorted entries, nor their sort order, is ever held. ``walk`` then walks the same runs
of sorted entries as ``broad_phase._pairs``, but tests each pair as it is found with the
filters of the exact phase that need no object data (``_boxes_meet``, ``_share_vertex``), so
the tens of millions of candidate pairs of a big mesh are never stored. The pairs come in
another order: in a cell, entries pair where their quantized x ranges meet, whatever order
equal keys sort in, and the caller's output is sorted by face pair, each pair found once.

An entry's box id, low-corner mask and quantized high x travel packed in one int64 (see
``PAY_*``): two arrays an entry, not four.
"""

from __future__ import annotations

import numba
import numpy as np

from nprcli.lines import broad_phase

# the grid's layout, written out here: numba's cache sees changes to this file only
CELL_BITS = 16
X_BITS = 14
if (CELL_BITS, X_BITS) != (broad_phase.CELL_BITS, broad_phase.X_BITS):
    raise ImportError("nprcli.kernels.intersections: the grid's key layout differs from lines/broad_phase")
_TOP = (1 << X_BITS) - 1
PAY_MASK = X_BITS          # payload: box id << PAY_ID | low-corner mask << PAY_MASK | quantized high x
PAY_ID = X_BITS + 3
_CELL = ~np.int64(_TOP)    # clears the quantized low x of a key: its cell's first key
_SCALE = float(1 << X_BITS)


@numba.njit(cache=True, nogil=True)
def face_boxes(vertices, faces, lo, hi):
    """Fill lo, hi (3, F) with the lower and upper corners of each face's box (faces (F, 3)
    of vertices (V, 3)), as ``np.minimum`` / ``np.maximum`` of the corners in order (NaN
    spreads)."""
    for f in range(faces.shape[0]):
        i0, i1, i2 = faces[f, 0], faces[f, 1], faces[f, 2]
        for c in range(3):
            x0, x1, x2 = vertices[i0, c], vertices[i1, c], vertices[i2, c]
            m = x0 if (x0 < x1 or x0 != x0) else x1
            lo[c, f] = m if (m < x2 or m != m) else x2
            m = x0 if (x0 > x1 or x0 != x0) else x1
            hi[c, f] = m if (m > x2 or m != m) else x2


@numba.njit(cache=True, nogil=True, inline="always")
def _box_cells(lo, hi, b, pad, origin, cell):
    """Box b of lo, hi (3, N) grown by pad: its low cell packed as in a sort key, quantized low
    and high x, and cells an axis less one, as ``broad_phase._entries`` computes them."""
    packed = np.int64(0)
    qlo = qhi = np.int64(0)
    s0 = s1 = s2 = np.int64(0)
    for c in range(3):
        fa = ((lo[c, b] - pad) - origin[c]) / cell
        fb = ((hi[c, b] + pad) - origin[c]) / cell
        ac, bc = np.floor(fa), np.floor(fb)
        if c == 0:
            qlo = np.int64(min(np.floor((fa - ac) * _SCALE), _TOP))
            qhi = np.int64(min(np.floor((fb - bc) * _SCALE), _TOP))
            s0 = np.int64(bc - ac)
        elif c == 1:
            s1 = np.int64(bc - ac)
        else:
            s2 = np.int64(bc - ac)
        packed |= np.int64(ac) << ((2 - c) * CELL_BITS)
    return packed << X_BITS, qlo, qhi, s0, s1, s2


@numba.njit(cache=True, nogil=True)
def _cells(lo, hi, ids, pad, origin, cell):
    """Per box ids[r] of lo, hi (3, N) grown by pad: (N,) packed low cells, quantized low and
    high x, and (N, 3) cells an axis less one (see ``_box_cells``)."""
    n = len(ids)
    packed = np.zeros(n, np.int64)
    qlo = np.zeros(n, np.int64)
    qhi = np.zeros(n, np.int64)
    span = np.zeros((n, 3), np.int64)
    for r in range(n):
        packed[r], qlo[r], qhi[r], span[r, 0], span[r, 1], span[r, 2] = _box_cells(lo, hi, ids[r], pad, origin, cell)
    return packed, qlo, qhi, span


@numba.njit(cache=True, nogil=True)
def entries(lo, hi, ids, pad, origin, cell):
    """The grid entries of boxes ids (K,) int of lo, hi (3, N) grown by pad, at cells of size
    ``cell`` from ``origin`` (3,): (key (E,) int64, payload (E,) int64), one for each cell a
    box touches, in no particular order; key and payload as ``broad_phase._entries`` makes
    key, box id (ids[r], not r), mask and high x."""
    packed, qlo, qhi, span = _cells(lo, hi, ids, pad, origin, cell)
    count = 0
    for r in range(len(ids)):
        count += (span[r, 0] + 1) * (span[r, 1] + 1) * (span[r, 2] + 1)
    key = np.empty(count, np.int64)
    pay = np.empty(count, np.int64)
    at = 0
    for r in range(len(ids)):
        owner = np.int64(ids[r]) << PAY_ID
        for dz in range(span[r, 2] + 1):
            for dy in range(span[r, 1] + 1):
                for dx in range(span[r, 0] + 1):
                    k = packed[r] + (((np.int64(dx) << (2 * CELL_BITS)) | (np.int64(dy) << CELL_BITS) | dz) << X_BITS)
                    key[at] = k + qlo[r] if dx == 0 else k
                    mask = (1 if dx == 0 else 0) | (2 if dy == 0 else 0) | (4 if dz == 0 else 0)
                    pay[at] = owner | (np.int64(mask) << PAY_MASK) | (qhi[r] if dx == span[r, 0] else _TOP)
                    at += 1
    return key, pay


WIDE = 8   # box_keys' code of a box more than two cells wide along some axis
META_CODE = X_BITS         # box_keys' meta: box id << META_ID | code << META_CODE | quantized high x
META_ID = X_BITS + 4
_OFFSET_KEY = np.array([((dx << (2 * CELL_BITS)) | (dy << CELL_BITS) | dz) << X_BITS
                        for dz in (0, 1) for dy in (0, 1) for dx in (0, 1)], np.int64)   # slot = dx | dy << 1 | dz << 2
_SLOT_MASK = np.array([(dx == 0) | (dy == 0) << 1 | (dz == 0) << 2
                       for dz in (0, 1) for dy in (0, 1) for dx in (0, 1)], np.int64)  # its low-corner mask


@numba.njit(cache=True, nogil=True)
def box_keys(lo, hi, ids, pad, origin, cell):
    """Per box ids[r] of lo, hi (3, N) grown by pad: the key of its low-corner entry (K,) int64
    and (K,) int64 meta, ids[r] << META_ID | code << META_CODE | its quantized high x (code:
    bit c set where it spans two cells along axis c, WIDE where it spans more along some
    axis); and the count of entries of the boxes that are not wide."""
    n = len(ids)
    key = np.empty(n, np.int64)
    meta = np.empty(n, np.int64)
    count = 0
    for r in range(n):
        packed, qlo, qhi, s0, s1, s2 = _box_cells(lo, hi, ids[r], pad, origin, cell)
        key[r] = packed + qlo
        if s0 > 1 or s1 > 1 or s2 > 1:
            code = WIDE
        else:
            code = s0 | (s1 << 1) | (s2 << 2)
            count += (s0 + 1) * (s1 + 1) * (s2 + 1)
        meta[r] = (np.int64(ids[r]) << META_ID) | (code << META_CODE) | qhi
    return key, meta, count


@numba.njit(cache=True, nogil=True, inline="always")
def _fits(code, dx, dy, dz):
    """Whether a box of ``box_keys``' code has a cell at offset dx, dy, dz (each 0 or 1)."""
    return code != WIDE and dx <= (code & 1) and dy <= ((code >> 1) & 1) and dz <= (code >> 2)


@numba.njit(cache=True, nogil=True, inline="always")
def _next_box(key, meta, slot, r):
    """The first box from r on (of ``merged_entries``' boxes) with a cell at offset ``slot``,
    and that entry's key (the int64 maximum past the last)."""
    n = len(key)
    dx, dy, dz = slot & 1, (slot >> 1) & 1, slot >> 2
    while r < n:
        if _fits((meta[r] >> META_CODE) & 15, dx, dy, dz):
            return r, (key[r] if dx == 0 else key[r] & _CELL) + _OFFSET_KEY[slot]
        r += 1
    return r, np.iinfo(np.int64).max


@numba.njit(cache=True, nogil=True)
def merged_entries(key, meta, count, wide_key, wide_pay):
    """The grid entries of ``entries``, sorted by key, with a sentinel above every key at the
    end of the keys (E + 1,): from boxes (key, meta of ``box_keys``) sorted by key, ``count``
    their entries but the wide boxes', and those (wide_key, wide_pay) sorted already.

    The entries of one slot (one cell offset, dx, dy, dz in 0, 1) of the boxes in key order
    come in key order too (the offset moves every key alike; the low x, dropped past a box's
    first x cell, sorts below the cell's next key), so the sorted entries are a merge of
    eight runs and the wide ones: one sort of the boxes, not of their entries."""
    total = count + len(wide_key)
    out_key = np.empty(total + 1, np.int64)
    pay = np.empty(total, np.int64)
    big = np.iinfo(np.int64).max
    at = np.zeros(9, np.int64)     # each run's next box (run 8: the wide entries)
    head = np.full(9, big)         # each run's next key
    for slot in range(8):
        at[slot], head[slot] = _next_box(key, meta, slot, 0)
    if len(wide_key):
        head[8] = wide_key[0]
    for e in range(total):
        s = 0
        best = head[0]
        for t in range(1, 9):   # no branch: which run is next is a coin toss
            h = head[t]
            less = h < best
            s = t if less else s
            best = h if less else best
        out_key[e] = best
        r = at[s]
        if s == 8:
            pay[e] = wide_pay[r]
            at[8] = r + 1
            head[8] = wide_key[r + 1] if r + 1 < len(wide_key) else big
            continue
        m = meta[r]
        top = (m & _TOP) if (s & 1) == ((m >> META_CODE) & 1) else _TOP
        pay[e] = ((m >> META_ID) << PAY_ID) | (_SLOT_MASK[s] << PAY_MASK) | top
        at[s], head[s] = _next_box(key, meta, s, r + 1)
    out_key[total] = big
    return out_key, pay


@numba.njit(cache=True, nogil=True)
def walk(key, pay, probe_key, probe_pay, same, lo, hi, pad, fv, p, j, stop, out_i, out_j):
    """The pairs of ``broad_phase._pairs`` whose boxes meet and whose faces share no vertex,
    written to out_i, out_j (C,) int32 from the walk's state (probe p, entry j; j < 0: the
    start of p's run) until they are full or probe ``stop`` is reached.

    key (E + 1,) int64 sorted, with a sentinel, pay (E,) int64 (see ``entries``); the probes'
    likewise (P,), sorted too; same: the probes are the entries. lo, hi (3, N) float64 boxes,
    grown by pad as they are read, and fv (N, 3) corners of the box ids. Returns (pairs
    written, p, j): p == stop when the walk is done, else the state to go on from."""
    n = 0
    cap = len(out_i)
    count = min(stop, len(probe_key))
    lo0, lo1, lo2, hi0, hi1, hi2 = lo[0], lo[1], lo[2], hi[0], hi[1], hi[2]
    start = -1   # the first entry of the last probe's cell: the probes come in order
    while p < count:
        pk, pp = probe_key[p], probe_pay[p]
        lim = (pk & _CELL) | (pp & _TOP)
        if j < 0 and same:
            j = p + 1
        elif j < 0:
            if start < 0:
                start = np.searchsorted(key, pk & _CELL)
            while key[start] < (pk & _CELL):
                start += 1
            j = start
        a = np.uint64(pp >> PAY_ID)   # unsigned: no test for negative indices on each load
        m = pp >> PAY_MASK
        al0, al1, al2 = lo0[a] - pad, lo1[a] - pad, lo2[a] - pad
        ah0, ah1, ah2 = hi0[a] + pad, hi1[a] + pad, hi2[a] + pad
        a0, a1, a2 = fv[a, 0], fv[a, 1], fv[a, 2]
        while key[j] <= lim:   # the sentinel ends every run
            q = pay[j]
            b = np.uint64(q >> PAY_ID)
            # tests without branches: each outcome is a coin toss, a missed guess costs more than the loads
            ok = ((m | (q >> PAY_MASK)) & 7) == 7
            ok &= (al0 <= hi0[b] + pad) & (lo0[b] - pad <= ah0) & (al1 <= hi1[b] + pad) & (lo1[b] - pad <= ah1)
            ok &= (al2 <= hi2[b] + pad) & (lo2[b] - pad <= ah2)
            v0, v1, v2 = fv[b, 0], fv[b, 1], fv[b, 2]
            ok &= (a0 != v0) & (a1 != v0) & (a2 != v0) & (a0 != v1) & (a1 != v1) & (a2 != v1)   # no shared vertex
            ok &= (a0 != v2) & (a1 != v2) & (a2 != v2)
            if ok:
                if n == cap:
                    return n, p, j
                out_i[n] = a
                out_j[n] = b
                n += 1
            j += 1
        p += 1
        j = -1
    return n, p, j


@numba.njit(cache=True, nogil=True)
def _normal(v, i, j, k):
    """``intersections._cross(v[j] - v[i], v[k] - v[i])`` of rows of v (V, 3), as (3,) scalars."""
    e0, e1, e2 = v[j, 0] - v[i, 0], v[j, 1] - v[i, 1], v[j, 2] - v[i, 2]
    f0, f1, f2 = v[k, 0] - v[i, 0], v[k, 1] - v[i, 1], v[k, 2] - v[i, 2]
    return e1 * f2 - e2 * f1, e2 * f0 - e0 * f2, e0 * f1 - e1 * f0


@numba.njit(cache=True, nogil=True)
def _sides(v, corners, origin, n0, n1, n2):
    """Whether rows corners (3,) of v (V, 3) lie on both sides (rule s >= 0) of the plane
    through row origin of normal n; s as ``intersections._dot(v[c] - v[origin], n)``."""
    pos = 0
    for r in range(3):
        c = corners[r]
        s = (v[c, 0] - v[origin, 0]) * n0 + (v[c, 1] - v[origin, 1]) * n1 + (v[c, 2] - v[origin, 2]) * n2
        pos += s >= 0
    return 0 < pos < 3


@numba.njit(cache=True, nogil=True)
def straddling(vertices, faces, fa, fb, out):
    """Fill out (K,) bool: whether face pair (fa[k], fb[k]) passes the first test of
    ``intersections.triangle_pairs_segments`` (both faces with a plane, each with corners on
    both sides of the other's), by the same float operations in the same order: only these
    pairs can give a segment. vertices (V, 3) float64, faces (F, 3)."""
    for k in range(len(fa)):
        a, b = faces[fa[k]], faces[fb[k]]
        na0, na1, na2 = _normal(vertices, a[0], a[1], a[2])
        nb0, nb1, nb2 = _normal(vertices, b[0], b[1], b[2])
        out[k] = (na0 != 0 or na1 != 0 or na2 != 0) and (nb0 != 0 or nb1 != 0 or nb2 != 0) \
            and _sides(vertices, b, a[0], na0, na1, na2) and _sides(vertices, a, b[0], nb0, nb1, nb2)


@numba.njit(cache=True, nogil=True)
def object_bounds(face_object, face_lo, face_hi, lo, hi):
    """lo, hi (n_obj, 3) lowered and raised to every face box (3, F) of each object: the
    objects' bounds, as ``intersections._object_bounds`` takes them from the face boxes."""
    for f in range(face_object.shape[0]):
        k = face_object[f]
        for c in range(3):
            if face_lo[c, f] < lo[k, c]:
                lo[k, c] = face_lo[c, f]
            if face_hi[c, f] > hi[k, c]:
                hi[k, c] = face_hi[c, f]


@numba.njit(cache=True, nogil=True)
def object_vertex_bounds(face_object, faces, vertices, lo, hi):
    """lo, hi (n_obj, 3) lowered and raised to every vertex of each object's faces: the
    objects' bounds from the vertices their faces use (``intersections._object_bounds``)."""
    for f in range(face_object.shape[0]):
        k = face_object[f]
        for j in range(3):
            v = faces[f, j]
            for c in range(3):
                x = vertices[v, c]
                if x < lo[k, c]:
                    lo[k, c] = x
                if x > hi[k, c]:
                    hi[k, c] = x


@numba.njit(cache=True, nogil=True)
def object_local_ids(faces, order, offsets, present, n_vertices):
    """Per object k of ``present``: its faces' vertices renumbered by rank among the object's
    distinct vertices (``np.searchsorted(np.unique(fv), fv)`` of fv = faces[order[offsets[k]:
    offsets[k + 1]]]). Returns (local (F, 3) in ``order``'s layout, the distinct vertices of
    every object one after another (V',), where each object's start (n_obj + 1,))."""
    n_obj = offsets.shape[0] - 1
    local = np.zeros((offsets[n_obj], 3), np.int64)
    verts = np.empty(min(3 * offsets[n_obj], n_vertices * n_obj), np.int64)
    vstart = np.zeros(n_obj + 1, np.int64)
    is_present = np.zeros(n_obj, np.bool_)
    for k in present:
        is_present[k] = True
    stamp = np.full(n_vertices, -1, np.int64)   # the last object a vertex was seen in
    rank = np.empty(n_vertices, np.int64)
    n = 0
    for k in range(n_obj):
        vstart[k] = n
        if not is_present[k]:
            continue
        m = n
        for i in range(offsets[k], offsets[k + 1]):
            for j in range(3):
                v = faces[order[i], j]
                if stamp[v] != k:
                    stamp[v] = k
                    verts[m] = v
                    m += 1
        verts[n:m].sort()
        for r in range(n, m):
            rank[verts[r]] = r - n
        for i in range(offsets[k], offsets[k + 1]):
            for j in range(3):
                local[i, j] = rank[faces[order[i], j]]
        n = m
    vstart[n_obj] = n
    return local, verts[:n].copy(), vstart
