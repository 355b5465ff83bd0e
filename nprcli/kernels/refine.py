"""Compiled passes of adaptive refinement (``nprcli.mesh.refine``) over corner-group normals
(``CornerNormals``): the PN edge error of given faces, and the face masks that select and
close the split. The masks are exactly the numpy code's; the errors differ from it only in
the last bits (the depth is one dot product here, a BLAS product there), and only decide
which faces split."""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _next(h):
    return h + 1 if h % 3 < 2 else h - 2


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _same_normal(table, lab, a, b):
    ga, gb = lab[a], lab[b]
    if ga == gb:
        return True
    return table[ga, 0] == table[gb, 0] and table[ga, 1] == table[gb, 1] and table[ga, 2] == table[gb, 2]


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _smooth(e, halves, flat, table, lab):
    """Edge e has two faces that use the same corner normals on it (``_smooth_edge_mask``)."""
    h0, h1 = halves[e, 0], halves[e, 1]
    if h1 < 0:
        return False
    a0, b0 = h0, _next(h0)
    if flat[h1] == flat[a0]:
        a1, b1 = h1, _next(h1)
    else:
        a1, b1 = _next(h1), h1
    return _same_normal(table, lab, a0, a1) and _same_normal(table, lab, b0, b1)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def face_errors(ids, vertices, faces, table, label, face_edges, halves, eye, depth_axis, focal,
                ortho, pixel_scale, min_depth, max_slope):
    """(K,) worst PN edge bulge in px over the smooth edges of faces ``ids`` (K,):
    ``refine._face_errors``. table (G, 3), label (F, 3) the corner normals; depth_axis (3,)
    the camera's forward row."""
    flat = faces.reshape(-1)
    lab = label.reshape(-1)
    out = np.zeros(ids.shape[0])
    for i in range(ids.shape[0]):
        f = ids[i]
        best = 0.0
        for k in range(3):
            if not _smooth(face_edges[f, k], halves, flat, table, lab):
                continue
            j = (k + 1) % 3
            v0, v1 = faces[f, k], faces[f, j]
            g0, g1 = label[f, k], label[f, j]
            d0 = vertices[v1, 0] - vertices[v0, 0]
            d1 = vertices[v1, 1] - vertices[v0, 1]
            d2 = vertices[v1, 2] - vertices[v0, 2]
            length = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            w01 = d0 * table[g0, 0] + d1 * table[g0, 1] + d2 * table[g0, 2]
            w10 = -(d0 * table[g1, 0] + d1 * table[g1, 1] + d2 * table[g1, 2])
            if abs(w01) > max_slope * length or abs(w10) > max_slope * length:
                continue
            x = w01 * table[g0, 0] + w10 * table[g1, 0]
            y = w01 * table[g0, 1] + w10 * table[g1, 1]
            z = w01 * table[g0, 2] + w10 * table[g1, 2]
            dist = math.sqrt(x * x + y * y + z * z) / 8.0
            if ortho:
                err = dist * pixel_scale
            else:
                depth = 0.0
                for c in range(3):
                    depth += (0.5 * (vertices[v0, c] + vertices[v1, c]) - eye[c]) * depth_axis[c]
                err = dist * focal / max(depth, min_depth)
            if err > best:
                best = err
        out[i] = best
    return out


@numba.njit(cache=True, nogil=True, error_model="numpy")
def faces_on_edges(face_edges, hot):
    """(F,) bool: faces with an edge where ``hot`` (E,) is set."""
    nf = face_edges.shape[0]
    out = np.zeros(nf, np.bool_)
    for f in range(nf):
        out[f] = hot[face_edges[f, 0]] or hot[face_edges[f, 1]] or hot[face_edges[f, 2]]
    return out


@numba.njit(cache=True, nogil=True, error_model="numpy")
def close_cut(face_edges, cut):
    """Sets ``cut`` (E,) on the third edge of every face with two cut edges, until none has
    exactly two (``refine._cut_edges``'s closure; the same fixed point)."""
    nf = face_edges.shape[0]
    changed = True
    while changed:
        changed = False
        for f in range(nf):
            n = int(cut[face_edges[f, 0]]) + int(cut[face_edges[f, 1]]) + int(cut[face_edges[f, 2]])
            if n == 2:
                for k in range(3):
                    cut[face_edges[f, k]] = True
                changed = True


@numba.njit(cache=True, nogil=True, error_model="numpy")
def cut_counts(face_edges, cut):
    """(F,) int8 cut edges of each face."""
    nf = face_edges.shape[0]
    out = np.empty(nf, np.int8)
    for f in range(nf):
        out[f] = int(cut[face_edges[f, 0]]) + int(cut[face_edges[f, 1]]) + int(cut[face_edges[f, 2]])
    return out


@numba.njit(cache=True, nogil=True)
def contour_pieces(vertices, faces, ids, values, label, table, face_edges, halves, n_edges, eye, ortho, forward,
                   two_eps):
    """The smooth-contour segment of each face ``ids`` (K,) (``features.contour_segments``,
    the same bits): points (K, 2, 3) and normals (K, 2, 3) where d = values[label] changes
    sign on the face's edges (interpolated from each edge's lower vertex), chaining keys
    (K, 2) (the edge, or a key of the face's own on an edge that is not smooth), and (K,)
    whether the face's normal looks toward the eye at its centre."""
    flat = faces.reshape(-1)
    lab = label.reshape(-1)
    k_n = ids.shape[0]
    p = np.empty((k_n, 2, 3))
    normal = np.empty((k_n, 2, 3))
    keys = np.empty((k_n, 2), np.int64)
    front = np.empty(k_n, np.bool_)
    for r in range(k_n):
        f = ids[r]
        s0 = values[label[f, 0]] >= 0
        s1 = values[label[f, 1]] >= 0
        s2 = values[label[f, 2]] >= 0
        ch0, ch1, ch2 = s0 != s1, s1 != s2, s2 != s0
        first = 0 if ch0 else (1 if ch1 else 2)
        second = 2 if ch2 else (1 if ch1 else 0)
        for end in range(2):
            k = first if end == 0 else second
            i, j = k, (k + 1) % 3
            if faces[f, i] > faces[f, j]:
                a, b = j, i
            else:
                a, b = i, j
            da, db = values[label[f, a]], values[label[f, b]]
            t = da / (da - db)
            va, vb = faces[f, a], faces[f, b]
            ga, gb = label[f, a], label[f, b]
            for c in range(3):
                xa = vertices[va, c]
                p[r, end, c] = xa + t * (vertices[vb, c] - xa)
                na = table[ga, c]
                normal[r, end, c] = na + t * (table[gb, c] - na)
            e = face_edges[f, k]
            keys[r, end] = e if _smooth(e, halves, flat, table, lab) else n_edges + 3 * f + k
        v0, v1, v2 = faces[f, 0], faces[f, 1], faces[f, 2]
        e10 = vertices[v1, 0] - vertices[v0, 0]
        e11 = vertices[v1, 1] - vertices[v0, 1]
        e12 = vertices[v1, 2] - vertices[v0, 2]
        e20 = vertices[v2, 0] - vertices[v0, 0]
        e21 = vertices[v2, 1] - vertices[v0, 1]
        e22 = vertices[v2, 2] - vertices[v0, 2]
        cx, cy, cz = e11 * e22 - e12 * e21, e12 * e20 - e10 * e22, e10 * e21 - e11 * e20
        length = math.sqrt(cx * cx + cy * cy + cz * cz)
        if length > two_eps:
            nx, ny, nz = cx / length, cy / length, cz / length
        else:
            nx = ny = nz = 0.0
        if ortho:
            wx, wy, wz = -forward[0], -forward[1], -forward[2]
        else:
            wx = eye[0] - (vertices[v0, 0] + vertices[v1, 0] + vertices[v2, 0]) / 3.0
            wy = eye[1] - (vertices[v0, 1] + vertices[v1, 1] + vertices[v2, 1]) / 3.0
            wz = eye[2] - (vertices[v0, 2] + vertices[v1, 2] + vertices[v2, 2]) / 3.0
        front[r] = nx * wx + ny * wy + nz * wz > 0
    return p, normal, keys, front
