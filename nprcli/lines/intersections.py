"""Intersection lines: where two objects (or two distant parts of one mesh) pass through each
other. Exact triangle–triangle segments, found through a broad phase on bounding boxes.

Broad phase (lines/broad_phase): the faces of every searched object, and of the others those
inside a box overlap with another object, hashed into a multi-level grid (each face at the
level its size fits); pairs sharing a cell, a box overlap and no vertex go to the exact test.
Exact test (Möller): each triangle's two crossings of the other's plane, labelled with the
contour sign rule s = [d >= 0] so a vertex exactly on the plane never loses the segment; the
overlap of the two intervals on the planes' common line is the segment. Each end is "edge e of
one triangle crossing face f of the other", which is also the end of the neighbouring segment:
that pair is the chaining key (snapped to positions, see ``intersection_segments``).
"""

from __future__ import annotations

import numpy as np

from nprcli import jit
from nprcli.lines.broad_phase import candidate_pairs, cross_candidate_pairs, min_base
from nprcli.lines.features import TYPE_CODE, Segments
from nprcli.mesh.mesh import Mesh


def _cross(a, b):
    return np.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
                     a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                     a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], axis=-1)


def _dot(a, b):
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def _crossings(tri: np.ndarray, s: np.ndarray):
    """The two points where a triangle's edges cross the other plane (sign rule s >= 0).

    tri: (N, 3, 3); s: (N, 3) signed distances. Returns points (N, 2, 3) and edge slots (N, 2)."""
    lab = s >= 0
    change = lab != np.roll(lab, -1, axis=1)
    k0 = np.argmax(change, axis=1)
    k1 = 2 - np.argmax(change[:, ::-1], axis=1)
    pts, slots = [], []
    r = np.arange(len(tri))
    for k in (k0, k1):
        j = (k + 1) % 3
        si, sj = s[r, k], s[r, j]
        t = si / (si - sj)
        pts.append(tri[r, k] + t[:, None] * (tri[r, j] - tri[r, k]))
        slots.append(k)
    return np.stack(pts, axis=1), np.stack(slots, axis=1)


def triangle_pairs_segments(mesh: Mesh, fa: np.ndarray, fb: np.ndarray):
    """Exact intersection segments of face pairs. Returns (p (S, 2, 3), keys (S, 2), fa, fb)."""
    v = mesh.vertices
    A, B = v[mesh.faces[fa]], v[mesh.faces[fb]]
    nA = _cross(A[:, 1] - A[:, 0], A[:, 2] - A[:, 0])
    nB = _cross(B[:, 1] - B[:, 0], B[:, 2] - B[:, 0])
    sB = _dot(B - A[:, None, 0], nA[:, None, :])       # B's corners against A's plane
    sA = _dot(A - B[:, None, 0], nB[:, None, :])
    okA = np.abs(nA).sum(axis=1) > 0   # zero-area faces have no plane
    okB = np.abs(nB).sum(axis=1) > 0
    def mixed(s):  # some corner on each side of the plane
        pos = s >= 0
        return (pos[:, 0] != pos[:, 1]) | (pos[:, 1] != pos[:, 2])

    straddle = mixed(sB) & mixed(sA) & okA & okB
    idx = np.flatnonzero(straddle)
    if len(idx) == 0:
        return np.zeros((0, 2, 3)), np.zeros((0, 2), np.int64), idx, idx
    A, B, sA, sB, nA, nB = A[idx], B[idx], sA[idx], sB[idx], nA[idx], nB[idx]
    fa, fb = fa[idx], fb[idx]
    pa, ka = _crossings(A, sA)
    pb, kb = _crossings(B, sB)
    line = _cross(nA, nB)
    ta, tb = _dot(pa, line[:, None, :]), _dot(pb, line[:, None, :])
    a_lo, a_hi = np.argmin(ta, 1), np.argmax(ta, 1)
    b_lo, b_hi = np.argmin(tb, 1), np.argmax(tb, 1)
    r = np.arange(len(idx))
    lo_from_a = ta[r, a_lo] >= tb[r, b_lo]
    hi_from_a = ta[r, a_hi] <= tb[r, b_hi]
    t_lo = np.where(lo_from_a, ta[r, a_lo], tb[r, b_lo])
    t_hi = np.where(hi_from_a, ta[r, a_hi], tb[r, b_hi])
    good = (t_hi > t_lo) & (a_lo != a_hi) & (b_lo != b_hi)
    p_lo = np.where(lo_from_a[:, None], pa[r, a_lo], pb[r, b_lo])
    p_hi = np.where(hi_from_a[:, None], pa[r, a_hi], pb[r, b_hi])
    fe = mesh.face_edges
    nf = len(mesh.faces)
    # key: edge e (of the triangle the point comes from) crossing face f (the other one)
    key_lo = np.where(lo_from_a, fe[fa, ka[r, a_lo]] * nf + fb, fe[fb, kb[r, b_lo]] * nf + fa)
    key_hi = np.where(hi_from_a, fe[fa, ka[r, a_hi]] * nf + fb, fe[fb, kb[r, b_hi]] * nf + fa)
    p = np.stack([p_lo, p_hi], axis=1)[good]
    keys = np.stack([key_lo, key_hi], axis=1)[good]
    return p, keys, fa[good], fb[good]


SEPARATION = 1e-6  # relative plane distance beyond which rounding cannot make two faces cross


def _safely_separated(mesh: Mesh, fa: np.ndarray, fb: np.ndarray) -> np.ndarray:
    """(K,) True where one face lies wholly on one side of the other's plane by a margin (of
    SEPARATION times its size) that no rounding of a moved copy could cross."""
    v = mesh.vertices
    A, B = v[mesh.faces[fa]], v[mesh.faces[fb]]
    size = np.maximum(np.abs(A - A[:, :1]).max(axis=(1, 2)), np.abs(B - B[:, :1]).max(axis=(1, 2)))
    out = np.zeros(len(fa), bool)
    for P, Q in ((A, B), (B, A)):
        n = _cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0])
        s = _dot(Q - P[:, None, 0], n[:, None, :])
        margin = SEPARATION * np.sqrt(_dot(n, n)) * size
        out |= np.all(s > margin[:, None], axis=1) | np.all(s < -margin[:, None], axis=1)
    return out


def _object_faces(mesh: Mesh):
    """Faces by object: (order (F,) face ids grouped by object, ascending within each;
    offsets (n_obj + 1,) so object k's faces are order[offsets[k]:offsets[k + 1]]; the objects
    with faces; whether the faces were grouped already, as Mesh.from_objects makes them)."""
    fo = mesh.face_object
    grouped = bool(np.all(fo[1:] >= fo[:-1]))
    order = np.arange(len(fo)) if grouped else np.argsort(fo, kind="stable")
    counts = np.bincount(fo, minlength=len(mesh.object_names))
    return order, np.concatenate([[0], np.cumsum(counts)]), np.flatnonzero(counts), grouped


def _object_vertex_offsets(mesh: Mesh, offsets: np.ndarray):
    """(n_obj + 1,) first vertex id of each object, as Mesh.from_objects recorded them (each
    object owns a contiguous range); None for any other mesh."""
    known = mesh.assembly.vertex_offsets if mesh.assembly is not None else None
    if known is not None and len(known) == len(offsets):
        return np.asarray(known, np.int64)
    return None


def _face_boxes(mesh: Mesh, kern=None) -> tuple[np.ndarray, np.ndarray]:
    """(3, F) lower and upper corners of every face's box, one row an axis (by the kernels
    ``kern`` when given, see ``nprcli.jit``)."""
    if kern is not None:
        lo, hi = np.empty((3, len(mesh.faces))), np.empty((3, len(mesh.faces)))
        kern.face_boxes(np.ascontiguousarray(mesh.vertices, np.float64), np.ascontiguousarray(mesh.faces), lo, hi)
        return lo, hi
    small = len(mesh.vertices) < 2 ** 31
    ft = np.ascontiguousarray(mesh.faces.T, dtype=np.int32 if small else np.int64)
    lo, hi = np.empty((3, len(mesh.faces))), np.empty((3, len(mesh.faces)))
    for c in range(3):
        x = np.ascontiguousarray(mesh.vertices[:, c])
        x0, x1, x2 = x[ft[0]], x[ft[1]], x[ft[2]]
        np.minimum(np.minimum(x0, x1, out=lo[c]), x2, out=lo[c])
        np.maximum(np.maximum(x0, x1, out=hi[c]), x2, out=hi[c])
    return lo, hi


def _object_bounds(mesh: Mesh, order: np.ndarray, offsets: np.ndarray, present: np.ndarray, face_lo=None,
                   face_hi=None):
    """(n_obj, 3) lower and upper corners of each object's vertices: as Mesh.from_objects
    recorded them, else from the vertices its faces use (faces of object k: order[offsets[k]:
    offsets[k + 1]]), or from the faces' boxes (3, F) when given; empty objects get inverted
    boxes."""
    known = mesh.assembly.bounds if mesh.assembly is not None else None
    if known is not None and len(known) == len(offsets) - 1:
        return known[:, 0], known[:, 1]
    lo = np.full((len(offsets) - 1, 3), np.inf)
    hi = np.full((len(offsets) - 1, 3), -np.inf)
    kern = jit.kernels("intersections", len(mesh.faces))
    if kern is not None and len(present) and face_lo is not None:
        kern.object_bounds(mesh.face_object, np.ascontiguousarray(face_lo), np.ascontiguousarray(face_hi), lo, hi)
        return lo, hi
    if kern is not None and len(present) and mesh.vertices.dtype == np.float64:
        kern.object_vertex_bounds(mesh.face_object, np.ascontiguousarray(mesh.faces), mesh.vertices, lo, hi)
        return lo, hi
    if face_lo is not None and len(present):
        for c in range(3):
            lo[present, c] = np.minimum.reduceat(face_lo[c][order], offsets[present])
            hi[present, c] = np.maximum.reduceat(face_hi[c][order], offsets[present])
        return lo, hi
    for k in present:
        pts = mesh.vertices[mesh.faces[order[offsets[k]:offsets[k + 1]]].reshape(-1)]
        lo[k], hi[k] = pts.min(axis=0), pts.max(axis=0)
    return lo, hi


def _translated(a: np.ndarray, b: np.ndarray, size: float | None = None) -> bool:
    """Whether points b (N, 3) are points a moved by one translation (to rounding). ``size``:
    a's extent, max |a - a[0]|, when known."""
    if len(a) == 0 or len(b) != len(a):
        return False
    if size is None:
        size = float(np.abs(a - a[0]).max())
    size = size or 1.0
    d = b[:16] - a[:16]   # most non-copies differ in their first points already
    if float(np.abs(d - d[0]).max()) > 1e-11 * size:
        return False
    d = b - a
    return float(np.abs(d - d[0]).max()) <= 1e-11 * size


def _find_copies(mesh: Mesh, order: np.ndarray, offsets: np.ndarray, present: np.ndarray, vert_off) -> list[int]:
    """For each object, an earlier object it is a translated copy of (the same faces on
    correspondingly numbered vertices), else itself. Mesh.from_objects has found objects with
    the same cleaned faces already; any other mesh (a refined one) is compared here."""
    n_obj = len(offsets) - 1
    known = mesh.assembly.copy_of if mesh.assembly is not None else None
    if known is not None and len(known) == n_obj and vert_off is not None:
        return [r if r != k and _translated(mesh.vertices[vert_off[r]:vert_off[r + 1]],
                                            mesh.vertices[vert_off[k]:vert_off[k + 1]]) else k
                for k, r in enumerate(known)]
    out = list(range(n_obj))
    firsts: dict[tuple, list] = {}
    kern = jit.kernels("intersections", len(mesh.faces))
    if kern is not None:   # every object's renumbering in one pass
        all_local, all_verts, vstart = kern.object_local_ids(np.ascontiguousarray(mesh.faces, np.int64),
                                                             np.asarray(order, np.int64),
                                                             np.asarray(offsets, np.int64),
                                                             np.asarray(present, np.int64), len(mesh.vertices))
    for k in present:
        if kern is not None:
            fv_len = offsets[k + 1] - offsets[k]
            verts = all_verts[vstart[k]:vstart[k + 1]]
            local = all_local[offsets[k]:offsets[k + 1]]
        else:
            fv = mesh.faces[order[offsets[k]:offsets[k + 1]]]
            fv_len = len(fv)
            verts = np.unique(fv)
            local = np.searchsorted(verts, fv)
        bucket = firsts.setdefault((fv_len, len(verts)), [])
        pts = None
        for r, r_pts, r_size, r_local in bucket:
            if pts is None:
                pts = mesh.vertices[verts]
            if np.array_equal(local, r_local) and _translated(r_pts, pts, r_size):
                out[k] = r
                break
        else:
            pts = mesh.vertices[verts] if pts is None else pts
            bucket.append((k, pts, float(np.abs(pts - pts[0]).max()) if len(pts) else 0.0, local))
    return out


def _objects_may_touch(mesh: Mesh) -> bool:
    """Whether any two objects' bounding boxes overlap (no per-face work for meshes from
    Mesh.from_objects, which recorded each object's box)."""
    n_obj = len(mesh.object_names)
    if n_obj < 2:
        return False
    order, offsets, present, _ = _object_faces(mesh)
    lo, hi = _object_bounds(mesh, order, offsets, present)
    lo, hi = lo[present], hi[present]
    overlap = np.all((lo[:, None] <= hi[None]) & (lo[None] <= hi[:, None]), axis=2)
    np.fill_diagonal(overlap, False)
    return bool(overlap.any())


def _search_faces(mesh, order, offsets, obj_lo, obj_hi, searched, lo, hi):
    """(K,) ascending ids of the faces the search needs: every face of a searched object, and
    of the others those inside their object's box overlap with another object's box; and the
    faces of the objects either holds (whose sizes set the grid's cell)."""
    n_obj = len(offsets) - 1
    overlap = np.all((obj_lo[:, None] <= obj_hi[None]) & (obj_lo[None] <= obj_hi[:, None]), axis=2)
    np.fill_diagonal(overlap, False)
    need = np.zeros(len(mesh.faces), bool)
    used = np.zeros(len(mesh.faces), bool)
    for k in range(n_obj):
        f = order[offsets[k]:offsets[k + 1]]
        if searched[k]:
            need[f] = used[f] = True
            continue
        if not overlap[k].any():
            continue
        used[f] = True
        inside = np.zeros(len(f), bool)
        for b in np.flatnonzero(overlap[k]):
            olo, ohi = np.maximum(obj_lo[k], obj_lo[b]), np.minimum(obj_hi[k], obj_hi[b])
            here = np.ones(len(f), bool)
            for c in range(3):
                here &= (lo[c][f] <= ohi[c]) & (hi[c][f] >= olo[c])
            inside |= here
        need[f[inside]] = True
    return np.flatnonzero(need), (slice(None) if used.all() else np.flatnonzero(used))


def _median_extent(lo, hi, used) -> float:
    """The median of the longest sides of the boxes lo, hi (3, F) of faces ``used`` (1 for none),
    with one array of the sides at a time."""
    ext, side = np.subtract(hi[0], lo[0]), np.empty(lo.shape[1])
    for c in (1, 2):
        np.maximum(ext, np.subtract(hi[c], lo[c], out=side), out=ext)
    del side
    ext = ext[used]
    return 1.0 * float(np.median(ext, overwrite_input=True)) if len(ext) else 1.0


def _between_objects(lo, hi, ids, order, offsets, obj_lo, obj_hi, cell, origin, skip, fv, kern):
    """Yield candidate pairs (local indices into ids, faces of different objects; ids None:
    every face, local index = face id) for every pair of objects whose boxes overlap, but
    those with both objects in ``skip`` (n_obj,), from the faces inside that overlap. With
    ``kern`` (see ``nprcli.jit``), only those whose boxes meet and whose faces (fv (K, 3)
    corners) share no vertex."""
    overlap = np.all((obj_lo[:, None] <= obj_hi[None]) & (obj_lo[None] <= obj_hi[:, None]), axis=2)
    overlap &= ~(skip[:, None] & skip[None, :])
    local = None
    if ids is not None:
        local = np.full(len(order), -1)
        local[ids] = np.arange(len(ids))
    for a, b in zip(*np.nonzero(np.triu(overlap, 1))):
        olo, ohi = np.maximum(obj_lo[a], obj_lo[b]), np.minimum(obj_hi[a], obj_hi[b])
        sides = []
        for k in (a, b):
            r = order[offsets[k]:offsets[k + 1]]
            if local is not None:
                r = local[r]
                r = r[r >= 0]   # ids holds every face inside an overlap
            inside = np.ones(len(r), bool)
            for c in range(3):
                inside &= (lo[c][r] <= ohi[c]) & (hi[c][r] >= olo[c])
            sides.append(r[inside])
        sel = np.concatenate(sides)
        side = np.arange(len(sel)) >= len(sides[0])
        corners = fv[sel] if kern is not None else None
        for i, j in cross_candidate_pairs(lo[:, sel], hi[:, sel], side, cell, origin, corners, kern):
            yield sel[i], sel[j]


def _candidates(lo, hi, pad, ids, local_obj, searched, order, offsets, obj_lo, obj_hi, cell, origin, fv, kern):
    """Yield candidate pairs (local indices into ids, or face ids when ids is None): inside and
    between the searched objects from one grid of their faces (boxes grown by the pad), and
    between any other two objects (order not None: there are others) from the faces inside
    their boxes' overlap. With ``kern`` (see ``nprcli.jit``), only those whose boxes (grown
    by the pad inside searched objects) meet and whose faces (fv (K, 3) corners) share no
    vertex."""
    if searched.any():
        mine = searched[local_obj]
        if mine.all():
            del mine
            yield from candidate_pairs(lo, hi, cell, origin, pad, corners=fv, kern=kern)
        else:
            sub = np.flatnonzero(mine)
            del mine
            corners = fv[sub] if kern is not None else None
            for i, j in candidate_pairs(lo[:, sub], hi[:, sub], cell, origin, pad, corners=corners, kern=kern):
                yield sub[i], sub[j]
            del sub, corners
    if order is not None:
        yield from _between_objects(lo, hi, ids, order, offsets, obj_lo, obj_hi, cell, origin, searched, fv, kern)


def _overlapped(work, chunks, ahead: int = 2):
    """``work(*chunk)`` of every chunk, in order, on a second thread while the next chunks are
    found: numpy lets go of the GIL in its array loops, so the broad phase (this thread) and
    the exact tests (the other) share two cores. At most ``ahead`` chunks wait, so memory
    stays bounded; results come back in the chunks' order, so the output does not change."""
    from collections import deque
    from concurrent.futures import ThreadPoolExecutor

    first = next(chunks, None)
    if first is None:
        return
    second = next(chunks, None)
    if second is None:   # one chunk (small meshes): no thread
        yield work(*first)
        return
    with ThreadPoolExecutor(max_workers=1) as pool:
        waiting = deque([pool.submit(work, *first), pool.submit(work, *second)])
        for chunk in chunks:
            if len(waiting) >= ahead:
                yield waiting.popleft().result()
            waiting.append(pool.submit(work, *chunk))
        while waiting:
            yield waiting.popleft().result()


def _boxes_meet(lo, hi, i, j, pad: float = 0.0):
    """(K,) True where boxes i and j, grown by pad, overlap. lo, hi: (3, N) coordinates, one
    row an axis."""
    ok = None
    for c in range(3):
        li, lj, hi_, hj = lo[c][i], lo[c][j], hi[c][i], hi[c][j]
        if pad:   # as the grown corners lo - pad, hi + pad would compare
            li -= pad
            lj -= pad
            hi_ += pad
            hj += pad
        meet = li <= hj
        meet &= lj <= hi_
        if ok is None:
            ok = meet
        else:
            ok &= meet
    return ok


def _share_vertex(fv, i, j):
    """(K,) True where faces i and j (rows of fv (N, 3), one column a corner) share a vertex."""
    a0, a1, a2 = fv[i, 0], fv[i, 1], fv[i, 2]
    out = np.zeros(len(i), bool)
    for c in range(3):
        b = fv[j, c]
        out |= (a0 == b) | (a1 == b) | (a2 == b)
    return out


def intersection_segments(mesh: Mesh, within_objects: bool = False) -> tuple[Segments, np.ndarray]:
    """Intersection lines between objects (and inside each object when ``within_objects``).
    Returns the segments and the (S, 2) face pairs they come from.

    Pairs of one object are searched with boxes grown by a pad, and those not safely apart
    are kept for its translated copies, which re-test only them (no search of their own)."""
    if not within_objects and not _objects_may_touch(mesh):
        return Segments.empty(), np.zeros((0, 2), np.int64)
    n_obj = len(mesh.object_names)
    fo = mesh.face_object
    order, offsets, present, grouped = _object_faces(mesh)
    vert_off = _object_vertex_offsets(mesh, offsets) if grouped else None
    kern = jit.kernels("intersections", len(fo))
    lo, hi = _face_boxes(mesh, kern)
    obj_lo, obj_hi = _object_bounds(mesh, order, offsets, present, lo, hi)
    copy_of = _find_copies(mesh, order, offsets, present, vert_off) if within_objects and len(present) > 1 \
        else list(range(n_obj))
    searched = np.zeros(n_obj, bool)
    if within_objects:
        searched[[k for k in present if copy_of[k] == k]] = True
    has_copy = np.zeros(n_obj, bool)
    has_copy[[r for k, r in enumerate(copy_of) if r != k]] = True
    ids, used = _search_faces(mesh, order, offsets, obj_lo, obj_hi, searched, lo, hi)
    cell = _median_extent(lo, hi, used)
    del used
    cell = max(cell, mesh.diagonal * 1e-9)
    # one object's boxes a little larger: a copy's rounding cannot add a pair
    pad = 1e-6 * max(cell, 2.0 * float((mesh.bounds[1] - mesh.bounds[0]).max()) / (1 << 20))
    cell = max(cell, min_base(mesh.bounds[0], mesh.bounds[1]))
    origin = mesh.bounds[0] - cell  # cell coordinates from 1 on
    whole = len(ids) == len(fo)           # ids is every face: local index = face id
    faces = mesh.faces
    small = len(mesh.vertices) < 2 ** 31
    if whole:
        ids, fv, local_obj = None, faces, fo   # (N, 3) corners: the faces themselves
    else:
        lo, hi = lo[:, ids], hi[:, ids]   # local: column r is face ids[r]
        fv = np.empty((len(ids), 3), np.int32 if small else np.int64)
        for c in range(3):
            fv[:, c] = faces[:, c][ids]
        local_obj = fo[ids]
    if not small:   # the kernels' walk writes int32 box ids
        kern = None
    # the kernels' first step of the exact test repeats numpy's float64 operations
    vertices = mesh.vertices if kern is not None and mesh.vertices.dtype == np.float64 else None
    position = None
    if has_copy.any():   # each face's index among its object's faces
        position = np.empty(len(fo), np.int32 if len(fo) < 2 ** 31 else np.int64)
        position[order] = np.arange(len(fo)) - np.repeat(offsets[:-1], np.diff(offsets))
    parts_p, parts_k, parts_a, parts_b = [], [], [], []
    unsafe_o, unsafe_i, unsafe_j = [], [], []   # per searched object with copies: pairs a copy must re-test

    def exact(fi, fj):
        p, k, fa, fb = triangle_pairs_segments(mesh, fi, fj)
        parts_p.append(p)
        parts_k.append(k)
        parts_a.append(fa)
        parts_b.append(fb)

    within = bool(searched.any())
    grow = pad if within else 0.0   # the boxes pairs inside one object are hashed and tested with

    def narrow(i, j):
        """The exact test of one chunk of candidates: (p, keys, fa, fb) and its unsafe pairs."""
        if kern is None:   # the kernels' walk has dropped the pairs these drop, and of one object those apart
            # the grid pairs boxes whose x ranges meet: a y test first drops most of the others
            # (every test below implies it), then neighbours, most of what is left on a surface
            if grow:
                keep = lo[1][i] - grow <= hi[1][j] + grow
                keep &= lo[1][j] - grow <= hi[1][i] + grow
            else:
                keep = lo[1][i] <= hi[1][j]
                keep &= lo[1][j] <= hi[1][i]
            i, j = i[keep], j[keep]
            keep = ~_share_vertex(fv, i, j)
            i, j = i[keep], j[keep]
        if n_obj > 1:
            oi = local_obj[i]
            same = oi == local_obj[j]
            if within:
                keep = (~same | searched[oi]) & _boxes_meet(lo, hi, i, j, pad)
                keep[keep] = same[keep] | _boxes_meet(lo, hi, i[keep], j[keep])
            else:
                keep = ~same & _boxes_meet(lo, hi, i, j)
            i, j, same = i[keep], j[keep], same[keep]
        else:
            same = True
            if kern is None:
                keep = _boxes_meet(lo, hi, i, j, pad)
                i, j = i[keep], j[keep]
        fi, fj = (i.astype(np.int64), j.astype(np.int64)) if whole else (ids[i], ids[j])
        fi, fj = np.minimum(fi, fj), np.maximum(fi, fj)
        if vertices is None:
            out = triangle_pairs_segments(mesh, fi, fj)
        else:   # the exact test of only the pairs its first step keeps (a few in a hundred on a surface)
            keep = np.empty(len(fi), bool)
            kern.straddling(np.ascontiguousarray(vertices), np.ascontiguousarray(faces), fi, fj, keep)
            out = triangle_pairs_segments(mesh, fi[keep], fj[keep])
        unsafe = None
        if position is not None:
            mine = same & has_copy[fo[fi]]
            mi, mj = fi[mine], fj[mine]
            near = ~_safely_separated(mesh, mi, mj)
            unsafe = fo[mi[near]], position[mi[near]], position[mj[near]]
        return out, unsafe

    def collect(result):
        (p, k, fa, fb), unsafe = result
        parts_p.append(p)
        parts_k.append(k)
        parts_a.append(fa)
        parts_b.append(fb)
        if unsafe is not None:
            unsafe_o.append(unsafe[0])
            unsafe_i.append(unsafe[1])
            unsafe_j.append(unsafe[2])

    if n_obj == 1:
        order = None   # no other objects: no pairs between objects, no copies
    chunks = _candidates(lo, hi, pad, ids, local_obj, searched, order, offsets, obj_lo, obj_hi, cell, origin, fv,
                         kern)   # one chunk at a time: memory stays bounded
    for result in _overlapped(narrow, chunks):
        collect(result)
    chunks = lo = hi = fv = local_obj = None   # the boxes are done with: freed before the copies' tests
    if position is not None:
        uo, ui, uj = (np.concatenate(x + [np.zeros(0, np.int64)]) for x in (unsafe_o, unsafe_i, unsafe_j))
        by = np.argsort(uo, kind="stable")
        uo, ui, uj = uo[by], ui[by], uj[by]
        cut = np.searchsorted(uo, np.arange(n_obj + 1))
        for k in present:
            r = copy_of[k]
            if r != k:
                own = order[offsets[k]:offsets[k + 1]]
                exact(own[ui[cut[r]:cut[r + 1]]], own[uj[cut[r]:cut[r + 1]]])
    if not parts_p or sum(len(x) for x in parts_p) == 0:
        return Segments.empty(), np.zeros((0, 2), np.int64)
    p = np.concatenate(parts_p)
    keys = np.concatenate(parts_k)
    fa, fb = np.concatenate(parts_a), np.concatenate(parts_b)
    order = np.lexsort((fb, fa))  # pairs by face: the same order however they were found
    p, keys, fa, fb = p[order], keys[order], fa[order], fb[order]
    # chaining keys from positions: neighbouring segments compute a shared end by the same formula
    # (edge e crossing face f) and agree bit for bit, but where the curve passes exactly through
    # an edge of each mesh (symmetric, non-generic input) two formulas give the same point
    q = np.round((p.reshape(-1, 3) - mesh.bounds[0]) / (mesh.diagonal * 1e-9)).astype(np.int64)
    from nprcli.mesh.mesh import unique_rows
    _, keys = unique_rows(q)
    keys = keys.reshape(-1, 2)
    # drop zero-length pieces and duplicates (a curve along a shared edge comes from two pairs)
    ok = keys[:, 0] != keys[:, 1]
    p, keys, fa, fb = p[ok], keys[ok], fa[ok], fb[ok]
    first, _ = unique_rows(np.sort(keys, axis=1))
    first.sort()
    p, keys, fa, fb = p[first], keys[first], fa[first], fb[first]
    n = mesh.normals_of(fa) + mesh.normals_of(fb)
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    verts = np.concatenate([faces[fa], faces[fb]], axis=1)
    code = TYPE_CODE["intersection"]
    seg = Segments(p, np.stack([n, n], axis=1), np.full(len(p), code, np.int8), fa, verts,
                   keys + (code + 1) * (1 << 50), np.zeros(len(p), bool), fb)
    return seg, np.stack([fa, fb], axis=1)
