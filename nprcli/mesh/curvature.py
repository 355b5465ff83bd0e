"""Per-vertex curvature tensors and their derivatives (Rusinkiewicz 2004, "Estimating curvatures
and their derivatives on triangle meshes").

Each face fits its second fundamental form II = [[e, f], [f, g]] by least squares to the
differences of its corner normals along its three edges (dn = II de); the face tensors are then
rotated into each vertex's tangent frame and averaged with Voronoi corner-area weights. The
derivative tensor C = grad II (4 numbers: C111, C112, C122, C222 in the principal frame) is
fitted the same way, from the differences of the vertex tensors along the edges.

Sign convention: II = dn/dx with the mesh's outward normals, so a convex bump (a sphere) has
positive curvature and a saddle has k1 > 0 > k2.

Everything is vectorized over faces / corners, in blocks for big meshes: ~0.2 s for 70k faces;
the normal smoothing is compiled for big meshes (nprcli/kernels/curvature).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nprcli import jit
from nprcli.mesh.corners import CornerNormals
from nprcli.mesh.mesh import Mesh, scatter_add

MAX_SMOOTH_ITERATIONS = 200
LINE_SMOOTH = 0.015  # normal smoothing (fraction of the diagonal) for suggestive contours and ridges
BLOCK_FACES = 131_072  # faces per block of the per-face passes (one block: the whole mesh, up to this)
NEXT = np.array([1, 2, 0])
PREV = np.array([2, 0, 1])


@dataclass
class Curvature:
    """Per-vertex curvature. k1 >= k2 (V,) principal curvatures; d1, d2 (V, 3) unit principal
    directions (d2 = normal x d1); normal (V, 3) the frame normal; dcurv (V, 4) the derivative
    tensor C in the (d1, d2) frame: [C111, C112, C122, C222], so D_d1 k1 = dcurv[:, 0] and
    D_d2 k2 = dcurv[:, 3]; area (V,) Voronoi area (0 for unused vertices)."""

    k1: np.ndarray
    k2: np.ndarray
    d1: np.ndarray
    d2: np.ndarray
    normal: np.ndarray
    dcurv: np.ndarray
    area: np.ndarray

    @property
    def gaussian(self) -> np.ndarray:
        return self.k1 * self.k2

    @property
    def mean(self) -> np.ndarray:
        return 0.5 * (self.k1 + self.k2)

    def typical(self) -> float:
        """The mesh's typical curvature: area-weighted median of max(|k1|, |k2|). A scale for
        thresholds (1/r on a sphere of radius r); never zero."""
        k = np.maximum(np.abs(self.k1), np.abs(self.k2))
        ok = (self.area > 0) & np.isfinite(k)
        if not ok.any():
            return 1.0
        k, w = k[ok], self.area[ok]
        order = np.argsort(k)
        cw = np.cumsum(w[order])
        med = float(k[order][np.searchsorted(cw, 0.5 * cw[-1])])
        if med > 0:
            return med
        pos = k[k > 0]
        return float(np.median(pos)) if len(pos) else 1.0


def _dot(a, b):
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def _cross(a, b):
    return np.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
                     a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                     a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], axis=-1)


def _across(n):
    """(K, 3) a vector across each of the normals n (K, 3) (not unit): n crossed into the
    coordinate axis it has the least of."""
    axis = np.zeros_like(n)
    axis[np.arange(len(n)), np.argmin(np.abs(n), axis=1)] = 1.0
    return _cross(axis, n)


def _unit(v):
    n = np.sqrt(_dot(v, v))
    return v / np.where(n > 0, n, 1.0)[..., None]


def corner_areas(mesh: Mesh, block: slice = slice(None)) -> np.ndarray:
    """(F, 3) Voronoi area of each face corner (Meyer et al. 2003, as in trimesh2): the
    circumcentric split for acute triangles, half / quarter splits for obtuse ones. ``block``:
    of those faces only."""
    x = mesh.vertices[mesh.faces[block]]
    e = np.stack([x[:, 2] - x[:, 1], x[:, 0] - x[:, 2], x[:, 1] - x[:, 0]], axis=1)  # edge j opposite corner j
    area = mesh.face_areas[block]
    l2 = _dot(e, e)
    bcw = l2 * (l2[:, [1, 2, 0]] + l2[:, [2, 0, 1]] - l2)  # barycentric weights of the circumcentre
    out = np.zeros_like(l2)
    acute = (bcw > 0).all(axis=1)
    s = 0.5 * area / np.where(acute, bcw.sum(1), 1.0)
    out[acute] = (s[:, None] * (bcw[:, [1, 2, 0]] + bcw[:, [2, 0, 1]]))[acute]
    with np.errstate(divide="ignore", invalid="ignore"):
        for j in range(3):  # obtuse at corner j: the two other corners get their quarter, j the rest
            m = (~acute) & (bcw[:, j] <= 0) & (bcw[:, :j] > 0).all(axis=1)
            if not m.any():
                continue
            a, b = NEXT[j], PREV[j]
            ca = -0.25 * l2[m, b] * area[m] / _dot(e[m, j], e[m, b])
            cb = -0.25 * l2[m, a] * area[m] / _dot(e[m, j], e[m, a])
            out[m, a], out[m, b] = ca, cb
            out[m, j] = area[m] - ca - cb
    out[~np.isfinite(out)] = 0.0
    out[area <= mesh.area_epsilon] = 0.0
    return out


def _blocks(n: int):
    """Slices of ``BLOCK_FACES`` faces covering range(n): per-face temporaries stay small (a
    big mesh's would be hundreds of MB each, and this VM pays for every fresh page)."""
    return [slice(s, min(s + BLOCK_FACES, n)) for s in range(0, max(n, 1), BLOCK_FACES)]


def _rotated_frame_in_face(faces: np.ndarray, vertex_frame, face_frame):
    """Each corner's vertex tangent frame (u, v), rotated about u x v until its normal is the
    face's (trimesh2's rot_coord_sys), in the face's (t, b) coordinates: (m00, m01, m10, m11)
    (3F,) = (ru.t, ru.b, rv.t, rv.b), corners face by face.

    faces (F, 3); vertex_frame: (u, v, n) (V, 3) each; face_frame: (t, b, n_f) (F, 3) each. The
    rotation is r = x - d (x.p), with p = n_f - (n.n_f) n and d = (n + n_f) / (1 + n.n_f); as t,
    b are across n_f and u, v across n, r.t = x.t - (n.t)(x.n_f) / (1 + n.n_f): nine dot
    products per corner. A frame facing the other way is flipped."""
    g = [[np.ascontiguousarray(a[:, j])[:, None] for j in range(3)] for a in face_frame]

    def dots(a):   # (x.t, x.b, x.n_f) per corner for the vertex vectors a (V, 3)
        x = [np.ascontiguousarray(a[:, j])[faces] for j in range(3)]
        return [x[0] * gk[0] + x[1] * gk[1] + x[2] * gk[2] for gk in g]

    (ut, ub, un), (vt, vb, vn), (nt, nb, nd) = (dots(a) for a in vertex_frame)
    flip = nd <= -1.0 + 1e-12
    s = 1.0 / np.where(flip, 1.0, 1.0 + nd)
    st, sb = nt * s, nb * s
    m = (ut - st * un, ub - sb * un, vt - st * vn, vb - sb * vn)
    return tuple(np.where(flip, -x, y).reshape(-1) for x, y in zip((ut, ub, vt, vb), m))


def _project_II(ku, kuv, kv, r):
    u1, v1, u2, v2 = r
    nku = ku * u1 * u1 + 2 * kuv * u1 * v1 + kv * v1 * v1
    nkuv = ku * u1 * u2 + kuv * (u1 * v2 + u2 * v1) + kv * v1 * v2
    nkv = ku * u2 * u2 + 2 * kuv * u2 * v2 + kv * v2 * v2
    return nku, nkuv, nkv


def _project_C(c, r):
    u1, v1, u2, v2 = r
    a, b, cc, d = c[..., 0], c[..., 1], c[..., 2], c[..., 3]
    uu1, vv1, uu2, vv2 = u1 * u1, v1 * v1, u2 * u2, v2 * v2
    n0 = u1 * (a * uu1 + 3 * b * u1 * v1 + 3 * cc * vv1) + d * v1 * vv1
    n1 = (a * uu1 * u2 + b * (uu1 * v2 + 2 * u2 * u1 * v1)
          + cc * (u2 * vv1 + 2 * u1 * v1 * v2) + d * vv1 * v2)
    n2 = (a * u1 * uu2 + b * (uu2 * v1 + 2 * u1 * u2 * v2)
          + cc * (u1 * vv2 + 2 * u2 * v1 * v2) + d * v1 * vv2)
    n3 = u2 * (a * uu2 + 3 * b * u2 * v2 + 3 * cc * vv2) + d * v2 * vv2
    return np.stack([n0, n1, n2, n3], axis=-1)


def _tridiag(diag: list, off: np.ndarray, rhs: list, ok: np.ndarray) -> list:
    """Solve symmetric tridiagonal systems (one per row) with constant off-diagonal ``off``
    (Thomas algorithm, vectorized); rows not ``ok`` give zeros."""
    n = len(diag)
    cp, rp = [None] * n, [None] * n
    with np.errstate(divide="ignore", invalid="ignore"):
        den = diag[0]
        for i in range(n):
            if i:
                den = diag[i] - off * cp[i - 1]
            good = den > 0
            ok = ok & good
            inv = 1.0 / np.where(good, den, 1.0)
            cp[i] = off * inv
            rp[i] = (rhs[i] - (off * rp[i - 1] if i else 0.0)) * inv
    x = [None] * n
    x[n - 1] = rp[n - 1]
    for i in range(n - 2, -1, -1):
        x[i] = rp[i] - cp[i] * x[i + 1]
    return [np.where(ok & np.isfinite(xi), xi, 0.0) for xi in x]


def smoothing_iterations(mesh: Mesh, sigma: float) -> int:
    """One-ring averaging rounds whose spread is about ``sigma`` (a fraction of the diagonal of
    the mesh's largest part, see ``part_diagonal``): n rounds spread a value over
    sigma ~ l sqrt(3 n / 7), l the mean edge length."""
    if sigma <= 0 or len(mesh.edges) == 0:
        return 0
    e = mesh.vertices[mesh.edges]
    mean_edge = float(np.sqrt(((e[:, 1] - e[:, 0]) ** 2).sum(1)).mean())
    if mean_edge <= 0:
        return 0
    return int(min(MAX_SMOOTH_ITERATIONS, np.ceil(7.0 / 3.0 * (sigma * part_diagonal(mesh) / mean_edge) ** 2)))


def part_diagonal(mesh: Mesh) -> float:
    """The bounding-box diagonal of the mesh's largest connected part (most faces; the one
    with the smallest vertex id among equals): the size smoothing is relative to. For one
    connected surface it is the mesh's diagonal; for a scene of many parts merged into one
    file it is a part's, not the scene's, which would smooth each part over many times its
    own detail (and take hundreds of rounds)."""
    from nprcli.mesh.mesh import _joined_groups

    if len(mesh.faces) == 0:
        return mesh.diagonal
    e = mesh.edges
    root = _joined_groups(np.arange(len(mesh.vertices)), e[:, 0], e[:, 1])
    face_root = root[mesh.faces[:, 0]]
    count = np.bincount(face_root)
    if count.max() == len(mesh.faces):   # one part
        return mesh.diagonal
    part = np.unique(mesh.faces[face_root == int(np.argmax(count))])
    v = mesh.vertices[part]
    return float(np.linalg.norm(v.max(0) - v.min(0))) or mesh.diagonal


def vertex_curvatures(mesh: Mesh, corner_normals: np.ndarray | None = None,
                      smooth: float = 0.0) -> Curvature:
    """Principal curvatures, directions and the derivative tensor at every vertex.

    corner_normals (F, 3, 3): the normals whose differences define II (default: smooth
    area-weighted vertex normals); pass crease-split normals so a crease does not read as a huge
    curvature. ``smooth`` > 0 first smooths the normals over about that fraction of the largest
    part's bounding diagonal (repeated one-ring averaging; for noisy scans, ~0.005). Big meshes
    go through the per-face passes in blocks of ``BLOCK_FACES``.
    """
    f = mesh.faces
    nv, nf = len(mesh.vertices), len(f)
    if corner_normals is None:
        corner_normals = mesh.corner_normals()
    rounds = smoothing_iterations(mesh, smooth)
    if rounds > 0:
        N = _smooth_corner_normals(mesh, corner_normals, rounds)
    else:
        N = np.asarray(corner_normals, np.float64)
    blocks = _blocks(nf)
    ca = np.empty((nf, 3))
    point_area, nrm, fallback = np.zeros(nv), np.zeros((nv, 3)), np.zeros((nv, 3))
    for blk in blocks:   # corner areas, and the vertex normals' sums
        ca[blk] = c = corner_areas(mesh, blk)
        fv, Nb = f[blk].reshape(-1), N[blk]
        point_area += np.bincount(fv, weights=c.reshape(-1), minlength=nv)
        nrm += scatter_add(fv, (Nb * c[..., None]).reshape(-1, 3), nv)
        fallback += scatter_add(fv, Nb.reshape(-1, 3), nv)
    wgt = ca / np.where(point_area > 0, point_area, 1.0)[f]    # (F, 3) corner weights
    del ca

    # vertex frame: normal = corner-area weighted corner normals; any tangent
    nrm = np.where((_dot(nrm, nrm) > 0)[:, None], nrm, fallback)
    nrm = _unit(nrm)
    nrm[_dot(nrm, nrm) == 0] = (0.0, 0.0, 1.0)
    pu = _unit(_across(nrm))
    pv = _cross(nrm, pu)

    acc = np.zeros((nv, 3))
    kept = None   # one block's face frames serve both passes; a big mesh's are made again
    for blk in blocks:   # II per face, rotated into its corners' vertex frames and summed there
        fr = kept = _FaceFrames(mesh, blk, wgt, (pu, pv, nrm))
        # II per face from normal differences: tridiagonal normal equations
        Nb = N[blk]
        dn = Nb[:, PREV] - Nb[:, NEXT]
        dnu, dnv = _dot(dn, fr.t[:, None]), _dot(dn, fr.b[:, None])
        eu, ev = fr.eu, fr.ev
        fe, ff, fg = _tridiag([fr.uu, fr.uu + fr.vv, fr.vv], fr.uv,
                              [(dnu * eu).sum(1), (dnu * ev + dnv * eu).sum(1), (dnv * ev).sum(1)], fr.ok)
        w = fr.w
        ku, kuv, kv = _project_II(np.repeat(fe, 3), np.repeat(ff, 3), np.repeat(fg, 3), fr.m)
        acc += scatter_add(f[blk].reshape(-1), np.stack([ku * w, kuv * w, kv * w], axis=1), nv)
    k1, k2, d1, d2 = _diagonalize(acc[:, 0], acc[:, 1], acc[:, 2], pu, pv, nrm)
    # (d1, d2) in (pu, pv) per vertex, so the rotated principal frame is A @ M per corner
    A = (_dot(d1, pu), _dot(d1, pv), _dot(d2, pu), _dot(d2, pv))

    dcurv = np.zeros((nv, 4))
    for blk in blocks:   # the derivative tensor: the vertex tensors in the face frame, differenced along the edges
        fr = kept if len(blocks) == 1 else _FaceFrames(mesh, blk, wgt, (pu, pv, nrm))
        fv = f[blk].reshape(-1)
        m00, m01, m10, m11 = fr.m
        a00, a01, a10, a11 = (a[fv] for a in A)
        q00, q01 = a00 * m00 + a01 * m10, a00 * m01 + a01 * m11    # rotated d1 in (t, b)
        q10, q11 = a10 * m00 + a11 * m10, a10 * m01 + a11 * m11    # rotated d2 in (t, b)
        cu, cuv, cv = _project_II(k1[fv], 0.0, k2[fv], (q00, q10, q01, q11))
        cII = np.stack([cu, cuv, cv], axis=1).reshape(-1, 3, 3)    # (F, corner, [uu, uv, vv])
        dII = cII[:, PREV] - cII[:, NEXT]                          # (F, edge, 3)
        eu, ev, uu, uv, vv = fr.eu, fr.ev, fr.uu, fr.uv, fr.vv
        fC = _tridiag([uu, uu + vv, uu + vv, vv], uv,
                      [(eu * dII[..., 0]).sum(1), (ev * dII[..., 0] + eu * dII[..., 1]).sum(1),
                       (ev * dII[..., 1] + eu * dII[..., 2]).sum(1), (ev * dII[..., 2]).sum(1)], fr.ok)
        fC = np.repeat(np.stack(fC, axis=1), 3, axis=0)
        vc = _project_C(fC, (q00, q01, q10, q11)) * fr.w[:, None]
        dcurv += scatter_add(fv, vc, nv)
    return Curvature(k1, k2, d1, d2, nrm, dcurv, point_area)


class _FaceFrames:
    """Per face of a block: the frame (t, b) in its plane, its edges in it (eu, ev (K, 3), and
    uu, uv, vv their sums of products), ok (a face with area and finite coordinates), the corner
    weights w (3K,) (zero on faces not ok), and m: each corner's vertex frame rotated into the
    face, in (t, b) (see ``_rotated_frame_in_face``)."""

    def __init__(self, mesh: Mesh, blk: slice, wgt: np.ndarray, vertex_frame):
        f = mesh.faces[blk]
        x = mesh.vertices[f]
        e = np.stack([x[:, 2] - x[:, 1], x[:, 0] - x[:, 2], x[:, 1] - x[:, 0]], axis=1)  # (F, 3, 3)
        self.t = t = _unit(e[:, 0])
        fn = _unit(_cross(e[:, 0], e[:, 1]))
        self.b = b = _cross(fn, t)
        self.eu, self.ev = eu, ev = _dot(e, t[:, None]), _dot(e, b[:, None])          # (F, 3)
        self.ok = ok = (mesh.face_areas[blk] > mesh.area_epsilon) & np.isfinite(eu).all(1) & np.isfinite(ev).all(1)
        self.uu, self.uv, self.vv = (eu * eu).sum(1), (eu * ev).sum(1), (ev * ev).sum(1)
        self.m = _rotated_frame_in_face(f, vertex_frame, (t, b, fn))
        self.w = (wgt[blk] * ok[:, None]).reshape(-1)


def _diagonalize(ku, kuv, kv, pu, pv, nrm):
    """Principal curvatures k1 >= k2 and directions of the tensors (ku, kuv, kv) in (pu, pv)."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        h = 0.5 * (kv - ku) / np.where(kuv != 0, kuv, 1.0)
        root = np.sqrt(1.0 + h * h)
        tt = np.where(h < 0, 1.0 / (h - root), 1.0 / (h + root))
    tt = np.where((kuv != 0) & np.isfinite(tt), tt, 0.0)
    c = 1.0 / np.sqrt(1.0 + tt * tt)
    s = tt * c
    k1 = ku - tt * kuv
    k2 = kv + tt * kuv
    d1 = c[:, None] * pu - s[:, None] * pv
    d2 = s[:, None] * pu + c[:, None] * pv
    swap = k2 > k1
    k1, k2 = np.where(swap, k2, k1), np.where(swap, k1, k2)
    d1 = np.where(swap[:, None], d2, d1)
    d1 = _unit(d1)
    d2 = _cross(nrm, d1)
    return k1, k2, d1, d2


def _smooth_corner_normals(mesh: Mesh, N, iterations: int) -> np.ndarray:
    """Repeated one-ring averaging of the normals N (F, 3, 3), ``iterations`` times, over corner
    groups (the corners of a vertex with identical normals): across a crease, where the normals
    are split, the two sides stay apart and neither bends toward the other. Returns (F, 3, 3).

    A round gives each group the mean of itself and, for each of its corners, the face's two
    other corners: (1 - c) n + sum over its faces of the face's corner sum, over 1 + 2c, for a
    group of c corners; normalized. Per coordinate: three gathers and one bincount (big meshes:
    the compiled kernel, the same sums in the same order)."""
    from nprcli.mesh.mesh import unique_rows

    nf = len(mesh.faces)
    if isinstance(N, CornerNormals):   # the groups from its table's rows: G rows, not 3F corners
        key = np.concatenate([np.asarray(N.vertex, np.int64).reshape(-1, 1),
                              np.ascontiguousarray(N.table, np.float64).view(np.int64)], axis=1)
        first, row_group = unique_rows(key)
        flat = np.asarray(N.table, np.float64)
        group = row_group[N.label.reshape(-1)]
    else:
        flat = np.asarray(N, np.float64).reshape(-1, 3)
        key = np.concatenate([mesh.faces.reshape(-1, 1), np.ascontiguousarray(flat).view(np.int64)], axis=1)
        first, group = unique_rows(key)
    ng = len(first)
    count = np.bincount(group, minlength=ng)
    own = 1.0 - count
    inv_deg = 1.0 / (1.0 + 2.0 * count)
    k = jit.kernels("curvature", nf)
    if k is not None:   # the same rounds, compiled: one pass over the faces each
        xyz = k.smooth_rounds(np.array(flat[first], np.float64), np.ascontiguousarray(group.reshape(nf, 3)),
                              own, inv_deg, iterations)
        return xyz[group].reshape(nf, 3, 3)
    corner = [np.ascontiguousarray(group.reshape(nf, 3)[:, j]) for j in range(3)]
    xyz = [np.ascontiguousarray(flat[first, k]) for k in range(3)]
    face_sum, other = np.empty(nf), np.empty(nf)   # made once: a big mesh's are tens of MB
    for _ in range(iterations):
        out = []
        for x in xyz:
            np.take(x, corner[0], out=face_sum)
            for c in corner[1:]:
                np.take(x, c, out=other)
                face_sum += other
            acc = own * x   # + each corner's face sum, in corner order (bincount adds in order)
            acc += np.bincount(group, weights=np.repeat(face_sum, 3), minlength=ng)
            acc *= inv_deg
            out.append(acc)
        length = np.sqrt(out[0] * out[0] + out[1] * out[1] + out[2] * out[2])
        length[length == 0] = 1.0
        xyz = [c / length for c in out]
    return np.stack(xyz, axis=1)[group].reshape(nf, 3, 3)
