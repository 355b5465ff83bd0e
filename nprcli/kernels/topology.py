"""Compiled edge table and corner groups (``nprcli.mesh.topology.edge_table``,
``Mesh._corner_groups``): the same arrays, in O(H) passes instead of sorts and doubling rounds."""

from __future__ import annotations

import math

import numba
import numpy as np

from nprcli.jit import halves as halves_of, on_threads


@numba.njit(cache=True, nogil=True)
def _count_lower(faces, v0, v1, start):
    """start[v + 1] = half-edges whose lower vertex is v, for v0 <= v < v1."""
    for f in range(faces.shape[0]):
        for k in range(3):
            a, b = faces[f, k], faces[f, (k + 1) % 3]
            lo = min(a, b)
            if v0 <= lo < v1:
                start[lo + 1] += 1


@numba.njit(cache=True, nogil=True)
def _prefix(start):
    for v in range(1, start.shape[0]):
        start[v] += start[v - 1]


@numba.njit(cache=True, nogil=True)
def _fill_lower(faces, v0, v1, start, half, upper):
    """Half-edges 3 f + k of lower vertex v0 <= v < v1 put at start[v]..start[v + 1] (in
    ascending order: a counting sort is stable), then each group ordered by the upper vertex
    (insertion sort, stable). Returns the number of distinct edges among them."""
    fill = start[v0:v1].copy()
    for f in range(faces.shape[0]):
        for k in range(3):
            a, b = faces[f, k], faces[f, (k + 1) % 3]
            lo = min(a, b)
            if v0 <= lo < v1:
                i = fill[lo - v0]
                fill[lo - v0] = i + 1
                half[i] = 3 * f + k
                upper[i] = max(a, b)
    n_edges = 0
    for v in range(v0, v1):
        for i in range(start[v] + 1, start[v + 1]):
            u, h = upper[i], half[i]
            j = i - 1
            while j >= start[v] and upper[j] > u:
                upper[j + 1] = upper[j]
                half[j + 1] = half[j]
                j -= 1
            upper[j + 1] = u
            half[j + 1] = h
        prev = -1
        for i in range(start[v], start[v + 1]):
            if upper[i] != prev:
                n_edges += 1
                prev = upper[i]
    return n_edges


@numba.njit(cache=True, nogil=True)
def _edges_of_buckets(start, half, upper, v0, v1, e0, edges, face_edges, counts, halves):
    """Fills the table's rows from edge e0 on for lower vertices v0 <= v < v1, from
    ``_fill_lower``'s order."""
    e = e0 - 1
    for v in range(v0, v1):
        prev = -1
        for i in range(start[v], start[v + 1]):
            u = upper[i]
            if u != prev:
                e += 1
                edges[e, 0] = v
                edges[e, 1] = u
                counts[e] = 0
                halves[e, 0] = half[i]
                halves[e, 1] = -1
                prev = u
            elif counts[e] == 1:
                halves[e, 1] = half[i]
            counts[e] += 1
            face_edges[half[i]] = e


PARALLEL_FACES = 100_000  # from here the table is made on two threads, each for half the vertices


def edge_table(faces: np.ndarray, n_vertices: int, halves_dtype):
    """(edges (E, 2) int64, face_edges (F, 3) int64, counts (E,) int32, halves (E, 2)) exactly
    as ``topology.edge_table`` makes them: half-edges bucketed by their lower vertex, the
    vertices split in two ranges done on two threads (each reads every face, writes its own)."""
    faces = np.ascontiguousarray(faces, dtype=np.int64)
    nh = 3 * len(faces)
    id_type = np.int32 if max(nh, n_vertices) < 2 ** 31 else np.int64
    ranges = [(0, n_vertices // 2), (n_vertices // 2, n_vertices)] if len(faces) >= PARALLEL_FACES \
        else [(0, n_vertices)]
    start = np.zeros(n_vertices + 1, np.int64)
    half, upper = np.empty(nh, id_type), np.empty(nh, id_type)
    on_threads(ranges, lambda v0, v1: _count_lower(faces, v0, v1, start))
    _prefix(start)
    n_edges = on_threads(ranges, lambda v0, v1: _fill_lower(faces, v0, v1, start, half, upper))
    edges = np.empty((sum(n_edges), 2), np.int64)
    face_edges = np.empty(nh, np.int64)
    counts = np.empty(len(edges), np.int32)
    halves = np.empty((len(edges), 2), halves_dtype)
    first = np.concatenate([[0], np.cumsum(n_edges)[:-1]]).tolist()
    on_threads([(v0, v1, e0) for (v0, v1), e0 in zip(ranges, first)],
          lambda v0, v1, e0: _edges_of_buckets(start, half, upper, v0, v1, e0, edges, face_edges, counts, halves))
    return edges, face_edges.reshape(-1, 3), counts, halves


@numba.njit(cache=True, nogil=True, inline="always")
def _true_ids(hit, n):
    """(n,) ascending indices where the (N,) bool ``hit`` (n of them True) is set."""
    out = np.empty(n, np.int64)
    n = 0
    for f in range(hit.shape[0]):
        if hit[f]:
            out[n] = f
            n += 1
    return out


@numba.njit(cache=True, nogil=True, inline="always")
def _find(parent, c):
    root = c
    while parent[root] != root:
        root = parent[root]
    while parent[c] != root:  # path compression
        nxt = parent[c]
        parent[c] = root
        c = nxt
    return root


@numba.njit(cache=True, nogil=True, inline="always")
def _join(parent, a, b):
    ra, rb = _find(parent, a), _find(parent, b)
    if ra < rb:
        parent[rb] = ra
    elif rb < ra:
        parent[ra] = rb


@numba.njit(cache=True, nogil=True)
def corner_groups(flat, halves, smooth):
    """(3F,) labels of corners joined across the smooth edges (ids ``smooth``) whose two
    half-edges are halves[e] (E, 2), numbered by each group's smallest corner:
    ``Mesh._corner_groups``.
    A half-edge h runs from corner h's vertex to the next corner's in its face.

    Consistently oriented edges link each corner to the next around its vertex (across its
    outgoing edge) and the one before (across its incoming edge): each group is walked both
    ways from its smallest corner. Edges whose faces run the same way (a flipped face) then
    join the walked groups by union-find."""
    n = flat.shape[0]
    twin = np.full(n, -1, halves.dtype)
    same = 0
    for e in smooth:
        a, b = halves[e, 0], halves[e, 1]
        if flat[a] == flat[b]:
            same += 1
        else:
            twin[a] = b
            twin[b] = a
    label = np.full(n, -1, halves.dtype)
    groups = 0
    for c in range(n):
        if label[c] >= 0:
            continue
        g = groups
        groups += 1
        label[c] = g
        x = c
        while True:   # forward: the corner after the twin of x's outgoing half-edge
            t = twin[x]
            if t < 0:
                break
            y = t + 1 if t % 3 < 2 else t - 2
            if label[y] >= 0:
                break
            label[y] = g
            x = y
        x = c
        while True:   # backward: the twin of x's incoming half-edge starts at x's vertex
            p = twin[x - 1 if x % 3 > 0 else x + 2]
            if p < 0 or label[p] >= 0:
                break
            label[p] = g
            x = p
    if same == 0:
        return label
    parent = np.arange(groups).astype(halves.dtype)
    for e in smooth:
        a, b = halves[e, 0], halves[e, 1]
        if flat[a] == flat[b]:
            _join(parent, label[a], label[b])
            _join(parent, label[a + 1 if a % 3 < 2 else a - 2], label[b + 1 if b % 3 < 2 else b - 2])
    rank = np.empty(groups, halves.dtype)
    r = 0
    for g in range(groups):   # a root is its merged group's smallest (its first corner is too)
        root = _find(parent, g)
        if root == g:
            rank[g] = r
            r += 1
        else:
            rank[g] = rank[root]
    for c in range(n):
        label[c] = rank[label[c]]
    return label


@numba.njit(cache=True, nogil=True, inline="always")
def _length_with_area(cross, f, two_eps):
    """|cross[f]|, or 0 for a face of no more area than ``unit_normal_columns`` normalizes."""
    x, y, z = cross[f, 0], cross[f, 1], cross[f, 2]
    length = math.sqrt(x * x + y * y + z * z)
    return length if length > two_eps else 0.0


@numba.njit(cache=True, nogil=True)
def _areas(cross, f0, f1, areas):
    for f in range(f0, f1):
        x, y, z = cross[f, 0], cross[f, 1], cross[f, 2]
        areas[f] = math.sqrt(x * x + y * y + z * z) * 0.5


@numba.njit(cache=True, nogil=True)
def _flips_dihedral(cross, flat, halves, counts, eps, areas, flipped, cos, e0, e1):
    two_eps = 2 * eps
    for e in range(e0, e1):
        h0, h1 = halves[e, 0], halves[e, 1]
        two = h1 >= 0
        flip = two and flat[h0] == flat[h1]
        flipped[e] = flip
        f0 = h0 // 3
        f1 = h1 // 3 if two else f0
        l0, l1 = _length_with_area(cross, f0, two_eps), _length_with_area(cross, f1, two_eps)
        c = 0.0
        for k in range(3):  # unit components as numpy divides them: x / |x|, 0 where no area
            u0 = cross[f0, k] / l0 if l0 > 0.0 else 0.0
            u1 = cross[f1, k] / l1 if l1 > 0.0 else 0.0
            term = u0 * u1
            c = term if k == 0 else c + term
        if flip:
            c = -c
        if c < -1.0:
            c = -1.0
        elif c > 1.0:
            c = 1.0
        plain = two and not (areas[f0] <= eps) and not (areas[f1] <= eps)
        cos[e] = c if plain else 1.0
        if counts[e] > 2:
            cos[e] = -1.0


def areas_flips_dihedral(cross, flat, halves, counts, eps, areas, flipped, cos):
    """Fills areas (F,) = |cross| / 2, flipped (E,) (``topology.winding_flipped``) and cos (E,)
    (``topology.cos_dihedral`` of ``unit_normal_columns(cross, eps)``, faces of area <= eps
    flat), with the same bits; cross (F, 3), flat (3F,) the faces' corners. Big meshes on two
    threads (faces, then edges, in halves)."""
    on_threads(halves_of(len(cross), PARALLEL_FACES), lambda a, b: _areas(cross, a, b, areas))
    on_threads(halves_of(len(halves), PARALLEL_FACES),
               lambda a, b: _flips_dihedral(cross, flat, halves, counts, eps, areas, flipped, cos, a, b))


@numba.njit(cache=True, nogil=True, inline="always")
def _cross_of(vertices, faces, f):
    a, b, c = faces[f, 0], faces[f, 1], faces[f, 2]
    e10, e11, e12 = vertices[b, 0] - vertices[a, 0], vertices[b, 1] - vertices[a, 1], vertices[b, 2] - vertices[a, 2]
    e20, e21, e22 = vertices[c, 0] - vertices[a, 0], vertices[c, 1] - vertices[a, 1], vertices[c, 2] - vertices[a, 2]
    return e11 * e22 - e12 * e21, e12 * e20 - e10 * e22, e10 * e21 - e11 * e20


@numba.njit(cache=True, nogil=True)
def group_sums(vertices, faces, label, n_groups):
    """(G, 3) sums of the faces' edge cross products over the corners of each group, and (G,)
    each group's vertex: ``Mesh.corner_normals``'s bincounts, in their order (corner by
    corner), with ``face_cross``'s bits. label (3F,)."""
    sums = np.zeros((n_groups, 3))
    vertex = np.zeros(n_groups, np.int64)
    for f in range(faces.shape[0]):
        x, y, z = _cross_of(vertices, faces, f)
        for k in range(3):
            g = label[3 * f + k]
            sums[g, 0] += x
            sums[g, 1] += y
            sums[g, 2] += z
            vertex[g] = faces[f, k]
    return sums, vertex


@numba.njit(cache=True, nogil=True)
def vertex_sums(vertices, faces):
    """(V, 3) per-vertex sums of the faces' edge cross products, as ``Mesh.corner_normals``
    adds them: one running sum per corner slot k, the three then added in order."""
    nv = vertices.shape[0]
    part = np.zeros((3, nv, 3))
    for f in range(faces.shape[0]):
        x, y, z = _cross_of(vertices, faces, f)
        for k in range(3):
            v = faces[f, k]
            part[k, v, 0] += x
            part[k, v, 1] += y
            part[k, v, 2] += z
    out = np.empty((nv, 3))
    for v in range(nv):
        for c in range(3):
            out[v, c] = 0.0 + part[0, v, c] + part[1, v, c] + part[2, v, c]
    return out


@numba.njit(cache=True, nogil=True)
def kept_near(faces, nk, at):
    """Ascending ids f < nk of faces with two corners where ``at`` (V,) is set
    (``refined_edge_table``'s kept faces to tally again)."""
    hit = np.zeros(nk, np.bool_)
    n = 0
    for f in range(nk):
        m0, m1, m2 = at[faces[f, 0]], at[faces[f, 1]], at[faces[f, 2]]
        if (m0 and m1) or (m2 and (m0 or m1)):
            hit[f] = True
            n += 1
    return _true_ids(hit, n)


@numba.njit(cache=True, nogil=True)
def faces_at_vertices(faces, mask):
    """(K,) ascending ids of faces with a corner where ``mask`` (V,) is set."""
    hit = np.zeros(faces.shape[0], np.bool_)
    n = 0
    for f in range(faces.shape[0]):
        if mask[faces[f, 0]] or mask[faces[f, 1]] or mask[faces[f, 2]]:
            hit[f] = True
            n += 1
    return _true_ids(hit, n)


@numba.njit(cache=True, nogil=True)
def edge_map(n_edges, insert_at, dropped):
    """(E,) new id of each parent edge: i + (local edges inserted at or below i) - (dropped
    edges below i), -1 for the dropped. insert_at (L,) and dropped (D,) ascending."""
    out = np.empty(n_edges, np.int64)
    a = d = 0
    for i in range(n_edges):
        while a < insert_at.shape[0] and insert_at[a] <= i:
            a += 1
        while d < dropped.shape[0] and dropped[d] < i:
            d += 1
        out[i] = i + a - d
    for j in range(dropped.shape[0]):
        out[dropped[j]] = -1
    return out


@numba.njit(cache=True, nogil=True)
def shift_halves(halves, removed):
    """Renumbers in place the half-edges (>= 0) of kept faces past the removed faces
    (ascending ids): 3 fewer for each removed face below."""
    flat = halves.reshape(-1)
    for i in range(flat.shape[0]):
        h = flat[i]
        if h >= 0:
            f = h // 3
            lo, hi = 0, removed.shape[0]
            while lo < hi:  # removed faces below f
                mid = (lo + hi) // 2
                if removed[mid] < f:
                    lo = mid + 1
                else:
                    hi = mid
            flat[i] = h - 3 * lo


@numba.njit(cache=True, nogil=True)
def kept_face_edges(parent_face_edges, removed, edge_map, out):
    """out[:K] (K, 3) = edge_map of the kept faces' parent edges, the removed faces skipped."""
    r = j = 0
    for f in range(parent_face_edges.shape[0]):
        if r < removed.shape[0] and removed[r] == f:
            r += 1
            continue
        for k in range(3):
            out[j, k] = edge_map[parent_face_edges[f, k]]
        j += 1


@numba.njit(cache=True, nogil=True)
def sign_changes(values, label):
    """Ascending ids of the faces whose corners' values[label] (label (F, 3) into values (G,))
    are not all >= 0 or all < 0 (``CornerViewDots.changing``)."""
    nf = label.shape[0]
    hit = np.zeros(nf, np.bool_)
    n = 0
    for f in range(nf):
        a = values[label[f, 0]] >= 0
        if a != (values[label[f, 1]] >= 0) or a != (values[label[f, 2]] >= 0):
            hit[f] = True
            n += 1
    return _true_ids(hit, n)


@numba.njit(cache=True, nogil=True)
def splice_rows(src, drop, at, out):
    """``topology.splice`` on rows of bytes (N, W) uint8: out gets src's rows but ``drop``
    (ascending), in order, in the rows that are not ``at`` (ascending; filled by the caller)."""
    n_out, n_at, n_drop = out.shape[0], at.shape[0], drop.shape[0]
    i = d = a = o = 0
    while o < n_out:
        if a < n_at and at[a] == o:
            a += 1
            o += 1
            continue
        while d < n_drop and drop[d] == i:
            i += 1
            d += 1
        run = n_out - o
        if a < n_at:
            run = min(run, at[a] - o)
        if d < n_drop:
            run = min(run, drop[d] - i)
        out[o:o + run] = src[i:i + run]
        i += run
        o += run


@numba.njit(cache=True, nogil=True)
def group_view_dots(table, vertex, vertices, eye, forward, ortho):
    """(G,) d = n · (C - x) of each corner group (normal table[g], at vertex[g]), or n · -forward
    orthographic: ``Camera.view_dot`` of the groups, the same bits."""
    out = np.empty(table.shape[0])
    for g in range(table.shape[0]):
        v = vertex[g]
        acc = 0.0
        for k in range(3):
            b = -forward[k] if ortho else eye[k] - vertices[v, k]
            term = table[g, k] * b
            acc = term if k == 0 else acc + term
        out[g] = acc
    return out
