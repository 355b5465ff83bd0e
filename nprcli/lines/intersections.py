"""Intersection lines: where two objects (or two distant parts of one mesh) pass through each
other. Exact triangle–triangle segments, found through a broad phase on bounding boxes.

Broad phase: object pairs whose boxes overlap, then only the triangles inside the overlap,
hashed into a uniform grid; pairs sharing a cell (and a box overlap) go to the exact test.
Exact test (Möller): each triangle's two crossings of the other's plane, labelled with the
contour sign rule s = [d >= 0] so a vertex exactly on the plane never loses the segment; the
overlap of the two intervals on the planes' common line is the segment. Each end is "edge e of
one triangle crossing face f of the other", which is also the end of the neighbouring segment:
that pair is the chaining key (snapped to positions, see ``intersection_segments``).
"""

from __future__ import annotations

import numpy as np

from nprcli.lines.features import TYPE_CODE, Segments
from nprcli.mesh.mesh import Mesh

PAIR_CHUNK = 1 << 20


def _cross(a, b):
    return np.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
                     a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                     a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], axis=-1)


def _dot(a, b):
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


AXIS_BITS = 21  # cell coordinates packed 21 bits an axis into one int64 key


def _cell_entries(lo: np.ndarray, hi: np.ndarray, ids: np.ndarray, origin: np.ndarray, cell: float):
    """Every (cell key, index into ids) of the grid cells each face's box touches: (M,), (M,)."""
    a = np.floor((lo[ids] - origin) / cell).astype(np.int64)
    b = np.floor((hi[ids] - origin) / cell).astype(np.int64)
    span = b - a + 1
    count = span.prod(axis=1)
    owner = np.repeat(np.arange(len(ids)), count)
    k = np.arange(int(count.sum())) - np.repeat(np.cumsum(count) - count, count)
    sx, sy = span[owner, 0], span[owner, 1]
    key = ((a[owner, 0] + k % sx) << (2 * AXIS_BITS)) | ((a[owner, 1] + (k // sx) % sy) << AXIS_BITS) \
        | (a[owner, 2] + k // (sx * sy))
    return key, owner


def _cell_key(p: np.ndarray, origin: np.ndarray, cell: float) -> np.ndarray:
    c = np.floor((p - origin) / cell).astype(np.int64)
    return (c[:, 0] << (2 * AXIS_BITS)) | (c[:, 1] << AXIS_BITS) | c[:, 2]


def _keep(lo, hi, fi, fj, key, origin, cell):
    """Pairs whose boxes overlap, each kept in one cell only: the one holding the low corner
    of the two boxes' overlap (so no pair is found twice, with no sort to remove repeats)."""
    li, hi_, lj, hj = lo[fi], hi[fi], lo[fj], hi[fj]
    ok = np.ones(len(fi), bool)
    for c in range(3):  # column by column: no (N, 3) boolean reductions
        ok &= (li[:, c] <= hj[:, c]) & (lj[:, c] <= hi_[:, c])
    fi, fj, key = fi[ok], fj[ok], key[ok]
    ref = _cell_key(np.maximum(lo[fi], lo[fj]), origin, cell)
    ok = ref == key
    return fi[ok], fj[ok]


def _chunks(counts: np.ndarray):
    """Consecutive slices of ``counts`` whose sums stay near PAIR_CHUNK (at least one item)."""
    csum = np.cumsum(counts)
    first, n = 0, len(counts)
    while first < n:
        base = csum[first - 1] if first else 0
        last = max(first + 1, int(np.searchsorted(csum, base + PAIR_CHUNK, side="right")))
        yield first, min(last, n)
        first = last


def cross_pairs(lo, hi, ids_a, ids_b, origin, cell):
    """Yield candidate face pairs (fa from ids_a, fb from ids_b) whose boxes overlap, each once."""
    if len(ids_a) == 0 or len(ids_b) == 0:
        return
    ka, oa = _cell_entries(lo, hi, ids_a, origin, cell)
    kb, ob = _cell_entries(lo, hi, ids_b, origin, cell)
    order = np.argsort(kb, kind="stable")
    kb, ob = kb[order], ob[order]
    start = np.searchsorted(kb, ka, side="left")
    n = np.searchsorted(kb, ka, side="right") - start
    for f, g in _chunks(n):
        c = n[f:g]
        i = np.repeat(np.arange(f, g), c)
        j = start[i] + (np.arange(len(i)) - np.repeat(np.cumsum(c) - c, c))
        yield _keep(lo, hi, ids_a[oa[i]], ids_b[ob[j]], ka[i], origin, cell)


def self_pairs(lo, hi, ids, origin, cell, pad: float = 0.0, faces=None):
    """Yield candidate pairs (i < j) of faces in ``ids`` (ascending) whose boxes, grown by
    ``pad``, overlap; each once. With ``faces`` (the mesh's (F, 3)), pairs sharing a vertex
    are dropped first: on a surface mesh they are nearly all of a cell's pairs (98 % on the
    bunny), and the vertex test is cheaper than the box test."""
    if len(ids) < 2:
        return
    lo, hi = lo[ids] - pad, hi[ids] + pad   # local: row r is face ids[r]
    local_faces = None if faces is None else faces[ids]
    local = np.arange(len(ids))
    key, owner = _cell_entries(lo, hi, local, origin, cell)
    order = np.argsort(key, kind="stable")
    key, owner = key[order], owner[order]
    new = np.concatenate([[True], key[1:] != key[:-1]])
    start = np.flatnonzero(new)
    size = np.diff(np.concatenate([start, [len(owner)]]))
    later = np.repeat(size, size) - (np.arange(len(owner)) - np.repeat(start, size)) - 1
    for f, g in _chunks(later):
        c = later[f:g]
        i = np.repeat(np.arange(f, g), c)
        j = i + 1 + (np.arange(len(i)) - np.repeat(np.cumsum(c) - c, c))
        fi, fj, kk = owner[i], owner[j], key[i]
        if local_faces is not None:
            apart = _no_shared_vertex(local_faces[fi], local_faces[fj])
            fi, fj, kk = fi[apart], fj[apart], kk[apart]
        fi, fj = _keep(lo, hi, np.minimum(fi, fj), np.maximum(fi, fj), kk, origin, cell)
        yield ids[fi], ids[fj]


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


def _no_shared_vertex(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(K,) True where faces a (K, 3) and b (K, 3) have no vertex in common."""
    share = np.zeros(len(a), bool)
    for r in range(3):
        for c in range(3):
            share |= a[:, r] == b[:, c]
    return ~share


def _apart(faces: np.ndarray, fi: np.ndarray, fj: np.ndarray):
    """The pairs that share no vertex: faces sharing one meet along their shared edge or
    corner, not through each other."""
    ok = _no_shared_vertex(faces[fi], faces[fj])
    return fi[ok], fj[ok]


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


def _face_boxes(mesh: Mesh, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(K, 3) lower and upper corners of the given faces' boxes."""
    v, t = mesh.vertices, mesh.faces[f]
    p0, p1, p2 = v[t[:, 0]], v[t[:, 1]], v[t[:, 2]]
    return np.minimum(np.minimum(p0, p1), p2), np.maximum(np.maximum(p0, p1), p2)


def _object_bounds(mesh: Mesh, order: np.ndarray, offsets: np.ndarray, present: np.ndarray):
    """(n_obj, 3) lower and upper corners of each object's vertices: as Mesh.from_objects
    recorded them, else from the vertices its faces use (faces of object k: order[offsets[k]:
    offsets[k + 1]]); empty objects get inverted boxes."""
    known = mesh.assembly.bounds if mesh.assembly is not None else None
    if known is not None and len(known) == len(offsets) - 1:
        return known[:, 0], known[:, 1]
    lo = np.full((len(offsets) - 1, 3), np.inf)
    hi = np.full((len(offsets) - 1, 3), -np.inf)
    for k in present:
        pts = mesh.vertices[mesh.faces[order[offsets[k]:offsets[k + 1]]].reshape(-1)]
        lo[k], hi[k] = pts.min(axis=0), pts.max(axis=0)
    return lo, hi


def _translated(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether points b (N, 3) are points a moved by one translation (to rounding)."""
    if len(a) == 0 or len(b) != len(a):
        return False
    d = b - a
    size = float(np.abs(a - a[0]).max()) or 1.0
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
    for k in present:
        fv = mesh.faces[order[offsets[k]:offsets[k + 1]]]
        verts = np.unique(fv)
        local = np.searchsorted(verts, fv)
        bucket = firsts.setdefault((len(fv), len(verts)), [])
        for r, r_verts, r_local in bucket:
            if np.array_equal(local, r_local) and _translated(mesh.vertices[r_verts], mesh.vertices[verts]):
                out[k] = r
                break
        else:
            bucket.append((k, verts, local))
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


def intersection_segments(mesh: Mesh, within_objects: bool = False) -> tuple[Segments, np.ndarray]:
    """Intersection lines between objects (and inside each object when ``within_objects``).
    Returns the segments and the (S, 2) face pairs they come from."""
    if not within_objects and not _objects_may_touch(mesh):
        return Segments.empty(), np.zeros((0, 2), np.int64)
    n_obj = len(mesh.object_names)
    fo = mesh.face_object
    order, offsets, present, grouped = _object_faces(mesh)
    vert_off = _object_vertex_offsets(mesh, offsets) if grouped else None
    # face boxes only where some search needs them (np.empty leaves the other rows untouched)
    lo, hi = np.empty((len(fo), 3)), np.empty((len(fo), 3))
    filled = np.zeros(n_obj, bool)

    def boxes(objs):
        for k in objs:
            if not filled[k]:
                f = order[offsets[k]:offsets[k + 1]]
                lo[f], hi[f] = _face_boxes(mesh, f)
                filled[k] = True

    obj_lo, obj_hi = _object_bounds(mesh, order, offsets, present)
    overlap = np.all((obj_lo[:, None] <= obj_hi[None]) & (obj_lo[None] <= obj_hi[:, None]), axis=2)
    np.fill_diagonal(overlap, False)
    touching = list(zip(*np.nonzero(np.triu(overlap))))
    copy_of = _find_copies(mesh, order, offsets, present, vert_off) if within_objects else list(range(n_obj))
    searched = [k for k in present if copy_of[k] == k] if within_objects else []
    boxes(sorted({int(k) for pair in touching for k in pair} | set(searched)))
    sample = order[np.concatenate([np.arange(offsets[k], offsets[k + 1]) for k in np.flatnonzero(filled)]
                                  + [np.zeros(0, np.int64)])]
    ext = (hi[sample] - lo[sample]).max(axis=1)
    cell = 1.0 * float(np.median(ext)) if len(ext) else 1.0
    cell = max(cell, mesh.diagonal * 1e-9)
    cell = max(cell, 2.0 * float((mesh.bounds[1] - mesh.bounds[0]).max()) / (1 << (AXIS_BITS - 1)))
    origin = mesh.bounds[0] - cell  # cell coordinates from 0 to under 2 ** AXIS_BITS
    faces = mesh.faces
    parts_p, parts_k, parts_a, parts_b = [], [], [], []

    def exact(fi, fj):
        fi, fj = _apart(faces, fi, fj)
        p, k, fa, fb = triangle_pairs_segments(mesh, fi, fj)
        parts_p.append(p)
        parts_k.append(k)
        parts_a.append(fa)
        parts_b.append(fb)

    for a, b in touching:  # between objects: only inside their boxes' overlap
        olo, ohi = np.maximum(obj_lo[a], obj_lo[b]), np.minimum(obj_hi[a], obj_hi[b])
        side = []
        for k in (a, b):
            f = order[offsets[k]:offsets[k + 1]]
            lf, hf = lo[f], hi[f]
            inside = np.ones(len(f), bool)
            for c in range(3):
                inside &= (lf[:, c] <= ohi[c]) & (hf[:, c] >= olo[c])
            side.append(f[inside])
        for fi, fj in cross_pairs(lo, hi, side[0], side[1], origin, cell):
            exact(np.minimum(fi, fj), np.maximum(fi, fj))
    if within_objects:
        unsafe: dict[int, tuple] = {}   # per searched object: its pairs a copy must re-test
        for k in present:
            own = order[offsets[k]:offsets[k + 1]]          # ascending: local index = position
            r = copy_of[k]
            if r != k:
                li, lj = unsafe[r]
                exact(own[li], own[lj])
                continue
            keep_i, keep_j = [], []
            pad = 1e-6 * cell  # boxes a little larger: a copy's rounding cannot add a pair
            for fi, fj in self_pairs(lo, hi, own, origin, cell, pad, faces):  # no shared vertex
                exact(fi, fj)
                near = ~_safely_separated(mesh, fi, fj)
                keep_i.append(np.searchsorted(own, fi[near]))
                keep_j.append(np.searchsorted(own, fj[near]))
            unsafe[k] = (np.concatenate(keep_i + [np.zeros(0, np.int64)]),
                         np.concatenate(keep_j + [np.zeros(0, np.int64)]))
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
