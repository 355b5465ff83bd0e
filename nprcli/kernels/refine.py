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
def face_errors(vertices, faces, ids, table, label, face_edges, halves, eye, depth_axis, focal,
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


@numba.njit(cache=True, nogil=True, error_model="numpy")
def faces_at_vertices(faces, mask):
    """(K,) ascending ids of faces with a corner where ``mask`` (V,) is set."""
    nf = faces.shape[0]
    n = 0
    hit = np.zeros(nf, np.bool_)
    for f in range(nf):
        if mask[faces[f, 0]] or mask[faces[f, 1]] or mask[faces[f, 2]]:
            hit[f] = True
            n += 1
    out = np.empty(n, np.int64)
    n = 0
    for f in range(nf):
        if hit[f]:
            out[n] = f
            n += 1
    return out
