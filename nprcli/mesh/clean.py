"""Cleaning one object's raw triangles: unreferenced vertices, welding seams, degenerate,
duplicate and near-degenerate faces (needles, slivers, points, with the T-junctions they hid),
and a consistent outward winding. :class:`~nprcli.mesh.mesh.Mesh` joins the cleaned objects.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np

from nprcli import jit
from nprcli.mesh.load import RawObject
from nprcli.mesh.topology import (
    CHUNK,
    EdgeTable,
    _cross,
    _edge_vectors,
    edge_table,
    face_cross,
    unique_rows,
    vertex_columns,
    winding_flipped,
)

WELD_RELATIVE = 1e-9  # weld grid, relative to the bounding-box diagonal: seams and exact duplicates only


def _kernels(vertices: np.ndarray, faces: np.ndarray):
    """``nprcli.kernels.clean`` for cleaning these (F, 3) faces on float64 (V, 3) vertices, or
    None: the numpy code runs (small meshes, ``NPR_JIT=0``, other dtypes)."""
    if vertices.dtype != np.float64 or faces.dtype.kind not in "iu":
        return None
    return jit.kernels("clean", len(faces))


def _box(vertices: np.ndarray, k=None) -> tuple[np.ndarray, float]:
    """Low corner (3,) and diagonal length (1 when there is no extent) of (V, 3) vertices."""
    if k is not None and len(vertices):
        lo, hi = k.bounds(vertices)
        return lo, float(np.linalg.norm(hi - lo)) or 1.0
    lo = vertices.min(0)
    return lo, float(np.linalg.norm(vertices.max(0) - lo)) or 1.0


def _weld(vertices: np.ndarray, faces: np.ndarray, lo: np.ndarray, diag: float,
          k=None) -> tuple[np.ndarray, np.ndarray, int]:
    """Merge vertices closer than a diagonal-relative grid; returns (vertices, faces, merged).
    ``lo`` and ``diag`` are the vertices' ``_box``; ``k``: the kernels (``_kernels``)."""
    if k is not None:
        return k.weld(vertices, faces, lo, diag * WELD_RELATIVE)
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


def _distinct_faces(f: np.ndarray, n_vertices: int, k=None) -> np.ndarray:
    """Ids (ascending) of the first of each set of faces on the same three vertices."""
    if k is not None:
        return k.distinct_faces(f, n_vertices)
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


def orient_faces(vertices: np.ndarray, faces: np.ndarray, table=None, flipped=None,
                 k=None) -> tuple[np.ndarray, int]:
    """Make the winding consistent across every manifold edge, per connected patch, and point
    closed patches outward (positive signed volume), open ones the way most faces already
    were. Returns (faces, number flipped). Non-manifold edges do not propagate orientation.
    ``table`` is ``edge_table(faces, len(vertices))`` and ``flipped`` its
    ``winding_flipped`` when the caller has them already; ``k``: the kernels (``_kernels``).

    A breadth-first walk over faces, only when some edge has both faces running it the same
    way (clean meshes pay one vectorized check)."""
    nf = len(faces)
    if table is None:
        table = edge_table(faces, len(vertices))
    _, _, counts, halves = table
    if flipped is None:
        flipped = _winding_flipped(faces, halves, k)
    if not (k.any_flipped_pair(flipped, counts) if k is not None else (flipped & (counts == 2)).any()):
        return faces, 0                      # no edge has both faces running it the same way
    pair = counts == 2
    h0, h1 = halves[pair, 0], halves[pair, 1]
    same = flipped[pair]
    f0, f1 = h0 // 3, h1 // 3
    if k is not None:
        sign, patch, n_patch = k.orient_walk(f0, f1, same, nf)
    else:
        sign, patch, n_patch = _walk(f0, f1, same, nf)
    return _turn(vertices, faces, halves, counts, sign, patch, n_patch)


def _winding_flipped(faces: np.ndarray, halves: np.ndarray, k=None) -> np.ndarray:
    """``winding_flipped`` (E,), by the kernels ``k`` when given."""
    return winding_flipped(faces, halves) if k is None else k.winding_flipped(faces, halves)


def _walk(f0: np.ndarray, f1: np.ndarray, same: np.ndarray, nf: int) -> tuple[np.ndarray, np.ndarray, int]:
    """Breadth-first over the (P,) links f0 - f1 between faces (``same``: both faces run their
    edge the same way): (sign (F,) int8 +1 keep / -1 flip, patch (F,) int64, number of patches)."""
    # face adjacency (CSR) with the parity of each link
    src = np.concatenate([f0, f1])
    dst = np.concatenate([f1, f0])
    par = np.concatenate([same, same]).astype(np.int8)
    o = np.argsort(src, kind="stable")
    src, dst, par = src[o], dst[o], par[o]
    start = np.searchsorted(src, np.arange(nf + 1))
    dst_l, par_l, start_l = dst.tolist(), par.tolist(), start.tolist()
    sign_l = [0] * nf                       # 0 unvisited, +1 keep, -1 flip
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
    return np.array(sign_l, np.int8), np.array(patch_l, np.int64), n_patch


def _turn(vertices: np.ndarray, faces: np.ndarray, halves: np.ndarray, counts: np.ndarray, sign: np.ndarray,
          patch: np.ndarray, n_patch: int) -> tuple[np.ndarray, int]:
    """Faces (F, 3) turned by the walk's ``sign`` (F,) and per ``patch`` (F,), and how many flipped."""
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


def _shape(vertices: np.ndarray, faces: np.ndarray, point: float, k=None) -> tuple[np.ndarray, np.ndarray]:
    """Cross products (F, 3) (the same bits as ``face_cross``) and (F,) True for degenerate
    faces (see SLIVER_RATIO); ``point`` is the edge length below which a face is a point."""
    if k is not None:
        cross, bad, _ = k.shape(vertices, faces, SLIVER_RATIO, point)
        return cross, bad
    cols = vertex_columns(vertices, len(faces))
    cross = np.empty((len(faces), 3), vertices.dtype)
    bad = np.empty(len(faces), bool)
    for s in range(0, len(faces), CHUNK):  # a block at a time: bounded temporaries
        e1, e2 = _edge_vectors(cols, faces[s:s + CHUNK])
        c = _cross(e1, e2, out=cross[s:s + CHUNK])
        l1 = e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2]
        l2 = e2[0] * e2[0] + e2[1] * e2[1] + e2[2] * e2[2]
        l3 = l1 + l2 - 2.0 * (e1[0] * e2[0] + e1[1] * e2[1] + e1[2] * e2[2])  # |p2 - p1|**2
        longest = np.maximum(np.maximum(l1, l2), l3)
        twice_area2 = c[:, 0] * c[:, 0] + c[:, 1] * c[:, 1] + c[:, 2] * c[:, 2]
        bad[s:s + CHUNK] = (twice_area2 < (SLIVER_RATIO * longest) ** 2) | (longest < point * point)
    return cross, bad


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


def _remove_slivers(vertices: np.ndarray, faces: np.ndarray, diagonal: float, k=None) -> _Slivers:
    """Faces (F, 3) without degenerate ones (see SLIVER_RATIO), their neighbours kept joined:
    needles and point-like faces collapse (their short edges' vertices merge, every face on such
    an edge goes), collinear slivers go and the faces they glued at a T-junction are split at
    its vertex. Clean meshes pay one pass over the faces (the cross products are kept).
    ``k``: the kernels (``_kernels``)."""
    point = POINT_RELATIVE * diagonal
    n_in, merged, split = len(faces), 0, 0
    for _ in range(REPAIR_PASSES):
        cross, bad = _shape(vertices, faces, point, k)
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
    cross, bad = _shape(vertices, faces, point, k)  # out of passes: what is left goes as it is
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


class _Cleaned(NamedTuple):
    """One cleaned object: vertices (V, 3), faces (F, 3), its report, edge table (local ids),
    face cross products (F, 3), the faces right after welding (for recognising repeated copies;
    None when no copy needs them), which of the welded vertices are kept ((V_welded,) bool;
    None: all) and the table's winding flips."""

    vertices: np.ndarray
    faces: np.ndarray
    report: CleanReport
    table: EdgeTable
    cross: np.ndarray
    welded: np.ndarray | None
    kept: np.ndarray | None = None
    flipped: np.ndarray | None = None     # (E,) winding_flipped of the table


def _clean_object(o: RawObject, like: _Cleaned | None = None, copied: bool = False) -> _Cleaned:
    """Drop unreferenced vertices, weld seams, drop degenerate and duplicate faces, remove
    near-degenerate ones (``_remove_slivers``) and orient the winding. ``like`` is the cleaned
    result of an object with the same raw faces (a repeated part: instances, arrays of copies):
    when welding groups this object's vertices the same way, everything after welding depends
    on the faces alone and is taken over (if none of its faces is degenerate here: a copy
    scaled unevenly can have slivers the original has not). ``copied``: other objects repeat
    this one's faces (keep the welded faces to recognise them)."""
    r = CleanReport()
    k = _kernels(o.vertices, o.faces)
    v, f = _referenced(o.vertices, o.faces, k)
    r.unreferenced_dropped = len(o.vertices) - len(v)
    lo, diagonal = _box(v, k)
    v, f, r.welded = _weld(v, f, lo, diagonal, k)
    if like is not None and like.welded is not None and not like.report.faces_reoriented \
            and len(v) == (len(like.vertices) if like.kept is None else len(like.kept)) \
            and np.array_equal(f, like.welded):
        kept_v = v if like.kept is None else v[like.kept]
        cross, bad = _shape(kept_v, like.faces, POINT_RELATIVE * diagonal, k)
        if not bad.any():
            return _Cleaned(kept_v, like.faces, replace(like.report), like.table, cross, None, flipped=like.flipped)
    welded, welded_count = (f if copied else None), len(v)
    if k is not None and not k.count_degenerate(f):
        f = _distinct(f, len(v), r, k)
    else:
        ok = (f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])
        r.degenerate_dropped = int((~ok).sum())
        f = _distinct(f[ok] if r.degenerate_dropped else f, len(v), r, k)
        del ok
    s = _remove_slivers(v, f, diagonal, k)
    f, cross = s.faces, s.cross
    r.near_degenerate_dropped, r.sliver_vertices_merged, r.t_junctions_split = s.dropped, s.merged, s.split
    del s
    if r.sliver_vertices_merged:  # merging can make faces that were apart the same
        first = _distinct_faces(f, len(v), k)
        r.duplicate_faces_dropped += len(f) - len(first)
        f, cross = f[first], cross[first]
    kept = None
    if r.degenerate_dropped or r.near_degenerate_dropped:
        v, f, kept = _drop_unused(v, f, k)
        r.unreferenced_dropped += welded_count - len(v) - r.sliver_vertices_merged  # left without faces
    table = edge_table(f, len(v))        # shared by orientation and every later edge stage
    flipped = _winding_flipped(f, table.halves, k)
    f, r.faces_reoriented = orient_faces(v, f, table, flipped, k)
    if r.faces_reoriented:
        table = edge_table(f, len(v))
        flipped = _winding_flipped(f, table.halves, k)
        cross = face_cross(v, f) if k is None else k.shape(v, f, SLIVER_RATIO, 0.0)[0]
    return _Cleaned(v, f, r, table, cross, welded, kept, flipped)


def _referenced(vertices: np.ndarray, faces: np.ndarray, k=None) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V', 3) some face uses and the (F, 3) int64 faces renumbered to them (the
    faces as they are when every vertex is used)."""
    got = None if k is None else k.drop_unreferenced(vertices, faces)
    if got is not None:
        return got[0], got[1]
    used = np.flatnonzero(np.bincount(faces.reshape(-1), minlength=len(vertices)))
    if len(used) == len(vertices):
        return vertices, faces.astype(np.int64, copy=False)
    remap = np.full(len(vertices), -1, np.int64)
    remap[used] = np.arange(len(used))
    return vertices[used], remap[faces]


def _distinct(f: np.ndarray, n_vertices: int, r: CleanReport, k=None) -> np.ndarray:
    """Faces (F, 3) without repeats of the same three vertices (counted in ``r``)."""
    if not len(f):
        return f
    first = _distinct_faces(f, n_vertices, k)
    r.duplicate_faces_dropped += len(f) - len(first)
    return f[first] if len(first) < len(f) else f


def _drop_unused(v: np.ndarray, f: np.ndarray, k=None) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Vertices (V', 3) some face uses, faces renumbered, and (V,) which were kept (None: all)."""
    got = None if k is None else k.drop_unreferenced(v, f)
    if got is not None:
        return got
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
