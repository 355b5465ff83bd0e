"""Adaptive refinement near contours on PN triangles (Vlachos et al. 2001).

Only faces where the contour runs (and their edge neighbours) are split, 1-to-4, with red-green
closure so the mesh stays conforming. New vertices lie on the PN surface: each edge's cubic curve
depends only on its two end positions and the corner normals on it, so both faces of a smooth
edge put the midpoint at the same place (bit for bit: it is computed from the lower vertex id).
PN triangles need no manifold: open, dirty and non-manifold meshes refine the same way; across
crease, boundary and non-manifold edges the midpoint stays on the straight edge and each side
keeps its own normals.

The error estimate is image-space: how far the PN edge midpoint is from the flat one, in pixels
at that depth. Refinement stops when every contour face is under the tolerance.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nprcli import jit
from nprcli.camera import Camera
from nprcli.mesh.corners import CornerNormals
from nprcli.mesh.mesh import Mesh
from nprcli.mesh.topology import splice


@dataclass
class Refined:
    """A refined mesh with its corner normals (F, 3, 3) and crease edges (ids in mesh.edges).

    vertex_parents: one (K_l, 2) array per level: the ends of the edge each of that level's new
    vertices was put on (its ids follow the previous level's; the ends are older vertices)."""

    mesh: Mesh
    corner_normals: np.ndarray
    crease_edges: np.ndarray
    levels: int
    faces_split: int
    vertex_parents: tuple = ()


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.where(n > 0, v / np.where(n > 0, n, 1.0), v)


PARALLEL_FACES = 50_000  # faces whose errors are found on two threads, from here
MAX_EDGE_SLOPE = 0.7  # |n·d̂| above this: the normals do not describe a surface through the edge


def pn_edge_midpoint(p0, p1, n0, n1):
    """Midpoint and normal of the PN cubic edge curve between (p0, n0) and (p1, n1); (K, 3) each.

    Where a normal is far from perpendicular to the edge (a fold the crease filter left smooth,
    flipped winding) the PN curve overshoots wildly; the midpoint then stays on the straight
    edge. The midpoint normal is the normalized mean: PN's quadratic normal term reflects
    normals across such folds, and refinement must converge, not amplify.
    """
    d = p1 - p0
    length = np.sqrt(np.einsum("ij,ij->i", d, d))
    w01 = np.einsum("ij,ij->i", d, n0)
    w10 = np.einsum("ij,ij->i", -d, n1)
    b1 = (2 * p0 + p1 - w01[:, None] * n0) / 3.0
    b2 = (2 * p1 + p0 - w10[:, None] * n1) / 3.0
    mid = (p0 + 3 * b1 + 3 * b2 + p1) / 8.0
    steep = (np.abs(w01) > MAX_EDGE_SLOPE * length) | (np.abs(w10) > MAX_EDGE_SLOPE * length)
    mid = np.where(steep[:, None], 0.5 * (p0 + p1), mid)
    nm = _unit(n0 + n1)
    return mid, nm


def contour_faces(mesh: Mesh, corner_normals: np.ndarray, camera: Camera) -> np.ndarray:
    """(F,) bool: faces whose corner signs of d = n·(C − x) differ."""
    from nprcli.lines.features import corner_view_dot
    out = np.zeros(len(mesh.faces), bool)
    out[corner_view_dot(mesh, corner_normals, camera).changing()] = True
    return out


def edge_error_px(mesh: Mesh, corner_normals: np.ndarray, camera: Camera, faces=None) -> np.ndarray:
    """(F, 3) image-space distance (px) between the PN and the flat midpoint of each face edge
    (for the given face ids; corner_normals then belongs to those faces).

    The PN midpoint is the flat one moved by -(w01 n0 + w10 n1) / 8, with w01 = (p1 - p0)·n0
    and w10 = (p0 - p1)·n1 (see pn_edge_midpoint); steep edges do not move."""
    f = mesh.faces if faces is None else mesh.faces[faces]
    p = mesh.vertices[f]
    n = np.asarray(corner_normals)
    err = np.zeros(f.shape)
    for k in range(3):
        j = (k + 1) % 3
        p0, p1, n0, n1 = p[:, k], p[:, j], n[:, k], n[:, j]
        d = p1 - p0
        length = np.sqrt(np.einsum("ij,ij->i", d, d))
        w01 = np.einsum("ij,ij->i", d, n0)
        w10 = -np.einsum("ij,ij->i", d, n1)
        dist = np.linalg.norm(w01[:, None] * n0 + w10[:, None] * n1, axis=1) / 8.0
        steep = (np.abs(w01) > MAX_EDGE_SLOPE * length) | (np.abs(w10) > MAX_EDGE_SLOPE * length)
        dist[steep] = 0.0
        if camera.ortho:
            err[:, k] = dist * camera.pixel_scale
        else:
            flat = 0.5 * (p0 + p1)
            depth = np.maximum(camera.to_camera(flat)[:, 2], 1e-12 * mesh.diagonal)
            err[:, k] = dist * camera.focal / depth
    return err


def refine_near_contours(mesh: Mesh, corner_normals: np.ndarray, crease_edges: np.ndarray,
                         camera: Camera, tolerance_px: float, max_levels: int = 8,
                         max_faces: int = 4_000_000) -> Refined:
    """Split contour faces (and their neighbours) until their edge error is under tolerance."""
    crease_keys = (_edge_keys(mesh.edges[crease_edges], len(mesh.vertices)) if len(crease_edges)
                   else np.zeros(0, np.int64))
    levels = split = 0
    cur, cn = mesh, corner_normals
    smooth_new = np.zeros(len(mesh.vertices), bool)
    cur_creases = crease_edges
    parents = []
    near = contour_faces(cur, cn, camera)
    for _ in range(max_levels):
        if not near.any():
            break
        # contour faces first: when they are all within tolerance we are done, and a dense mesh
        # never pays for the neighbour ring
        near_ids = np.flatnonzero(near)
        near_err = _face_errors(cur, cn, camera, near_ids)
        if near_err.max(initial=0.0) <= tolerance_px:
            break
        ring = np.flatnonzero(_edge_neighbours(cur, near))   # each face's error is its own: the ring's alone
        mark = np.zeros(len(cur.faces), bool)
        mark[near_ids[near_err > tolerance_px]] = True
        mark[ring[_face_errors(cur, cn, camera, ring) > tolerance_px]] = True
        if not mark.any() or len(cur.faces) + 3 * int(mark.sum()) > max_faces:
            break
        cut = _cut_edges(cur, mark)
        cur, cn, crease_keys, new_smooth, keep, ends = _split(cur, cn, cut, crease_keys)
        parents.append(ends)
        n_kept = int(keep.sum())
        kept_near = near[keep]
        # untouched faces keep their place and their normals: only the new ones are re-tested
        fresh = np.zeros(len(cur.faces) - n_kept, bool)
        if len(fresh):
            sub = np.arange(n_kept, len(cur.faces))
            fresh = _contour_subset(cur, cn, camera, sub)
        near = np.concatenate([kept_near, fresh])
        smooth_new = np.concatenate([smooth_new, new_smooth])
        levels += 1
        split += int(mark.sum())
    if levels:
        cur_creases = _edges_with_keys(cur, crease_keys)
        cn = _geometric_normals_at(cur, cn, smooth_new)
    return Refined(cur, cn, cur_creases, levels, split, tuple(parents))  # levels == 0: the very same mesh


def _geometric_normals_at(mesh: Mesh, cn, vertex_mask: np.ndarray):
    """New vertices on smooth edges take their normals from the refined geometry (area-weighted
    over their faces), so the contour computed from the normals is the refined surface's own and
    rays toward it do not cross the sheet they lie on; other vertices keep their normals. Only
    the faces around those vertices are looked at. ``cn`` is the last split's own: a
    CornerNormals is updated in place (its table rows, or its labels)."""
    from nprcli.mesh.topology import face_cross
    if not vertex_mask.any():
        return cn
    k = jit.kernels("topology", len(mesh.faces))
    touch = (np.flatnonzero(vertex_mask[mesh.faces].any(axis=1)) if k is None
             else k.faces_at_vertices(mesh.faces, vertex_mask))
    f = mesh.faces[touch]
    cross = face_cross(mesh.vertices, f)
    at, local = np.unique(f, return_inverse=True)   # the vertices of those faces, and each corner's
    local = local.reshape(f.shape)
    acc = np.zeros((len(at), 3))
    for c in range(3):  # the same sums as over every face: other faces add nothing here
        acc[:, c] = sum(np.bincount(local[:, j], weights=cross[:, c], minlength=len(at)) for j in range(3))
    length = np.linalg.norm(acc, axis=1, keepdims=True)
    ok = (length[:, 0] > 0) & vertex_mask[at]
    verts = at[ok]
    if isinstance(cn, CornerNormals) and cn.per_vertex:  # the split's own table: rows replaced
        cn.table[verts] = acc[ok] / length[ok]
        return cn
    if isinstance(cn, CornerNormals):  # one new row per such vertex, its corners relabelled
        row = np.full(len(at), -1, np.int64)
        row[ok] = len(cn.table) + np.arange(len(verts))
        new_row = row[local]              # only faces at such vertices change
        label = cn.label                  # the split's own labels: relabelled in place
        label[touch] = np.where(new_row >= 0, new_row, label[touch])
        table = np.vstack([cn.table, acc[ok] / length[ok]])
        return CornerNormals(table, label, np.concatenate([cn.vertex, verts]))
    out = np.array(cn, copy=True)
    geo = acc[local] / np.where(length > 0, length, 1.0)[local]
    use = ok[local][..., None]
    out[touch] = np.where(use, geo, out[touch])
    return out


def _joined_normals(cn, keep: np.ndarray, faces_out: list, normals_out: list):
    """The split mesh's corner normals: the kept faces' (first, in order) and the new faces'
    (F_k, 3, 3) parts joined, or for CornerNormals the kept faces' labels followed by one new
    row per corner of every new face."""
    nk = int(keep.sum())
    n_new = sum(len(n) for n in normals_out)
    if not isinstance(cn, CornerNormals):
        out = np.empty((nk + n_new, 3, 3), np.asarray(cn).dtype)
        splice(np.asarray(cn), np.flatnonzero(~keep), out=out[:nk])
        if n_new:
            out[nk:] = np.concatenate(normals_out)
        return out
    table = np.vstack([cn.table] + [n.reshape(-1, 3) for n in normals_out])
    label = np.empty((nk + n_new, 3), np.int32 if len(table) < 2 ** 31 else np.int64)
    splice(cn.label, np.flatnonzero(~keep), out=label[:nk])
    label[nk:] = (len(cn.table) + np.arange(3 * n_new)).reshape(-1, 3)
    vertex = np.concatenate([cn.vertex] + [f.reshape(-1) for f in faces_out])
    return CornerNormals(table, label, vertex)


def _kernels(mesh: Mesh):
    return jit.kernels("refine", len(mesh.faces))


def _face_errors(mesh: Mesh, cn: np.ndarray, camera: Camera, faces: np.ndarray) -> np.ndarray:
    """(K,) worst PN edge bulge in px of the given faces; an edge whose two faces disagree in
    normals (crease, boundary) never gets a bulge."""
    if len(faces) == 0:
        return np.zeros(0)
    k = _kernels(mesh)
    if k is not None and isinstance(cn, CornerNormals):
        ids = np.asarray(faces, np.int64)
        args = (mesh.vertices, mesh.faces, cn.table, cn.label, mesh.face_edges, mesh.edge_halfedges, camera.eye,
                camera.rotation[2], float(camera.focal), bool(camera.ortho), float(camera.pixel_scale),
                1e-12 * mesh.diagonal, MAX_EDGE_SLOPE)
        parts = jit.on_threads(jit.halves(len(ids), PARALLEL_FACES), lambda a, b: k.face_errors(ids[a:b], *args))
        return np.concatenate(parts) if len(parts) > 1 else parts[0]
    err = edge_error_px(mesh, cn[faces], camera, faces)
    fe = mesh.face_edges[faces]
    smooth = _smooth_edges(mesh, cn, fe.reshape(-1)).reshape(fe.shape)
    return np.where(smooth, err, 0.0).max(axis=1)


def _cut_edges(mesh: Mesh, mark: np.ndarray) -> np.ndarray:
    """(E,) edges _split cuts: those of marked faces, closed so no face has exactly two."""
    fe = mesh.face_edges
    cut = np.zeros(len(mesh.edges), bool)
    cut[fe[mark].ravel()] = True
    k = _kernels(mesh)
    if k is not None:
        k.close_cut(fe, cut)
        return cut
    while True:
        promote = cut[fe].sum(axis=1) == 2
        if not promote.any():
            return cut
        cut[fe[promote].ravel()] = True


def _contour_subset(mesh: Mesh, cn: np.ndarray, camera: Camera, faces: np.ndarray) -> np.ndarray:
    x = mesh.vertices[mesh.faces[faces]]
    d = (cn[faces] * camera.view_vectors(x)).sum(axis=2)
    s = d >= 0
    return s.any(axis=1) & ~s.all(axis=1)


def _edge_keys(edges: np.ndarray, nv: int) -> np.ndarray:
    return edges[:, 0].astype(np.int64) * (nv + 1) + edges[:, 1]


def _edges_with_keys(mesh: Mesh, keys: np.ndarray) -> np.ndarray:
    """Ascending ids of the mesh's edges with the given keys (edges are in key order)."""
    all_keys = _edge_keys(mesh.edges, len(mesh.vertices))
    if not len(all_keys) or not len(keys):
        return np.zeros(0, np.int64)
    pos = np.minimum(np.searchsorted(all_keys, keys), len(all_keys) - 1)
    return np.unique(pos[all_keys[pos] == keys])


def _smooth_edges(mesh: Mesh, cn: np.ndarray, edges=None) -> np.ndarray:
    from nprcli.lines.features import _smooth_edge_mask
    return _smooth_edge_mask(mesh, cn, edges)


def _edge_neighbours(mesh: Mesh, mask: np.ndarray) -> np.ndarray:
    """(F,) faces sharing an edge with a masked face."""
    fe = mesh.face_edges
    hot = np.zeros(len(mesh.edges), bool)
    hot[fe[mask].ravel()] = True
    k = _kernels(mesh)
    return (hot[fe].any(axis=1) if k is None else k.faces_on_edges(fe, hot)) & ~mask


def _split(mesh: Mesh, cn: np.ndarray, cut: np.ndarray, crease_keys: np.ndarray):
    """Red-green split along the ``cut`` edges (from _cut_edges): faces with three cut edges
    1-to-4, faces with one 1-to-2, so the mesh stays conforming. Returns the new mesh (the
    untouched faces first, in order, then the new ones), its corner normals, the crease keys
    on it, which new vertices lie on smooth edges, (F,) the faces kept, and (K, 2) the ends of
    the edge each new vertex is put on, in the new vertices' order."""
    f, fe = mesh.faces, mesh.face_edges
    nv = len(mesh.vertices)
    cut_ids = np.flatnonzero(cut)
    mid_id = np.full(len(mesh.edges), -1, np.int64)
    mid_id[cut_ids] = nv + np.arange(len(cut_ids))
    # new vertex positions: PN midpoint on smooth edges (from the first face, canonical order)
    e = mesh.edges[cut_ids]
    f0 = mesh.faces_of_edges(cut_ids)[:, 0]
    k0 = np.argmax(f[f0] == e[:, 0:1], axis=1)
    k1 = np.argmax(f[f0] == e[:, 1:2], axis=1)
    p0, p1 = mesh.vertices[e[:, 0]], mesh.vertices[e[:, 1]]
    n0, n1 = cn[f0, k0], cn[f0, k1]
    pn_mid, _ = pn_edge_midpoint(p0, p1, n0, n1)
    smooth_cut = _smooth_edges(mesh, cn, cut_ids)
    new_pos = np.where(smooth_cut[:, None], pn_mid, 0.5 * (p0 + p1))
    vertices = np.vstack([mesh.vertices, new_pos])
    # per face, per edge k: midpoint normal from this face's own corner normals (canonical order)
    faces_out, normals_out, owner_out = [], [], []
    k = _kernels(mesh)
    n_cut = cut[fe].sum(axis=1, dtype=np.int8) if k is None else k.cut_counts(fe, cut)
    keep = n_cut == 0
    for count in (1, 3):
        sel = np.flatnonzero(n_cut == count)
        if len(sel) == 0:
            continue
        ff, cc = f[sel], cn[sel]
        mids, mid_n = [], []
        for k in range(3):
            j = (k + 1) % 3
            a, b = ff[:, k], ff[:, j]
            swap = a > b
            pa = np.where(swap[:, None], mesh.vertices[b], mesh.vertices[a])
            pb = np.where(swap[:, None], mesh.vertices[a], mesh.vertices[b])
            na = np.where(swap[:, None], cc[:, j], cc[:, k])
            nb = np.where(swap[:, None], cc[:, k], cc[:, j])
            _, nm = pn_edge_midpoint(pa, pb, na, nb)
            mids.append(mid_id[fe[sel, k]])
            mid_n.append(nm)
        m = np.stack(mids, axis=1)           # (S, 3) midpoint vertex ids (-1 if edge not cut)
        mn = np.stack(mid_n, axis=1)         # (S, 3, 3)
        if count == 3:
            v0, v1, v2 = ff[:, 0], ff[:, 1], ff[:, 2]
            m01, m12, m20 = m[:, 0], m[:, 1], m[:, 2]
            c0, c1, c2 = cc[:, 0], cc[:, 1], cc[:, 2]
            q01, q12, q20 = mn[:, 0], mn[:, 1], mn[:, 2]
            tris = [(v0, m01, m20, c0, q01, q20), (m01, v1, m12, q01, c1, q12),
                    (m20, m12, v2, q20, q12, c2), (m01, m12, m20, q01, q12, q20)]
        else:
            k = np.argmax(m >= 0, axis=1)     # the one cut edge k = (k, k+1); opposite corner k+2
            r = np.arange(len(sel))
            a, b, c = ff[r, k], ff[r, (k + 1) % 3], ff[r, (k + 2) % 3]
            ca, cb, cc2 = cc[r, k], cc[r, (k + 1) % 3], cc[r, (k + 2) % 3]
            mm, qm = m[r, k], mn[r, k]
            tris = [(a, mm, c, ca, qm, cc2), (mm, b, c, qm, cb, cc2)]
        for t in tris:
            faces_out.append(np.stack(t[:3], axis=1))
            normals_out.append(np.stack(t[3:], axis=1))
            owner_out.append(sel)
    nk = int(keep.sum())
    faces = np.empty((nk + sum(len(t) for t in faces_out), 3), np.int64)
    splice(f, np.flatnonzero(~keep), out=faces[:nk])
    if faces_out:
        faces[nk:] = np.concatenate(faces_out)
    parent = np.concatenate([np.flatnonzero(keep)] + owner_out)   # the face each new face comes from
    new = mesh.derive(vertices, faces, parent, keep=keep)
    if isinstance(cn, CornerNormals) and cn.per_vertex:
        # one normal per vertex stays so: a cut edge's midpoint normal is the same from every
        # face on it (from the two vertex normals, lower id first), and the labels are the faces
        _, mid_normals = pn_edge_midpoint(p0, p1, cn.table[e[:, 0]], cn.table[e[:, 1]])
        new_cn = CornerNormals(np.vstack([cn.table, mid_normals]), new.faces, np.arange(len(vertices)),
                               per_vertex=True)
    else:
        new_cn = _joined_normals(cn, keep, faces_out, normals_out)
    # split crease edges into their halves
    if len(crease_keys):
        old_keys = _edge_keys(mesh.edges[cut_ids], nv)
        is_crease = np.isin(old_keys, crease_keys)
        ce, cm = mesh.edges[cut_ids[is_crease]], mid_id[cut_ids[is_crease]]
        halves = np.concatenate([np.stack([ce[:, 0], cm], 1),
                                 np.stack([np.minimum(cm, ce[:, 1]), np.maximum(cm, ce[:, 1])], 1)])
        halves = np.sort(halves, axis=1)
        nv2 = len(vertices)
        rest = crease_keys[~np.isin(crease_keys, old_keys)]
        rest_e = np.stack([rest // (nv + 1), rest % (nv + 1)], axis=1)
        crease_keys = np.concatenate([_edge_keys(rest_e, nv2), _edge_keys(halves, nv2)])
    return new, new_cn, crease_keys, smooth_cut, keep, e
