"""Curvature on a refinement, carried from the mesh it refines.

Refinement (mesh/refine) keeps the mesh's vertices and adds, level by level, one vertex on each
edge it cuts. Curvature is a property of the surface the mesh samples, not of the extra samples
near this view's contours, so it is estimated once on the mesh (view-independent: shared by
every view and frame, and the same at every image size) and each new vertex takes the mean of
its edge ends' tensors, in its own tangent plane:

- the frame normal is the ends' mean normal;
- II is the mean of the ends' k1 d1 d1^T + k2 d2 d2^T (frame-free), restricted to that plane
  and diagonalized;
- C (the derivative tensor) is the mean of the ends' cubic forms evaluated on the new principal
  directions, each expressed in that end's (d1, d2) frame.

New vertices get no area, so ``Curvature.typical`` stays the mesh's own.
"""

from __future__ import annotations

import numpy as np

from nprcli.mesh.curvature import Curvature, _cross, _diagonalize, _dot, _unit


def carried_curvature(curv: Curvature, vertex_parents) -> Curvature:
    """``curv`` (per vertex of the refined mesh) extended to a refinement's new vertices.

    vertex_parents: one (K_l, 2) int array per refinement level (``Refined.vertex_parents``):
    the ends of the edge each new vertex of that level lies on, all older vertices."""
    parts = [np.asarray(p, np.int64).reshape(-1, 2) for p in vertex_parents]
    n_new = sum(len(p) for p in parts)
    if n_new == 0:
        return curv
    nv = len(curv.k1)
    out = Curvature(*(np.concatenate([a, np.zeros((n_new,) + a.shape[1:], a.dtype)])
                      for a in (curv.k1, curv.k2, curv.d1, curv.d2, curv.normal, curv.dcurv, curv.area)))
    start = nv
    for p in parts:   # a level's ends are all of earlier levels: each level at once
        new = slice(start, start + len(p))
        k1, k2, d1, d2, nrm, dc = _mean_tensors(out, p[:, 0], p[:, 1])
        out.k1[new], out.k2[new], out.d1[new], out.d2[new], out.normal[new], out.dcurv[new] = k1, k2, d1, d2, nrm, dc
        start += len(p)
    return out


def _mean_tensors(c: Curvature, a: np.ndarray, b: np.ndarray):
    """(k1, k2, d1, d2, normal, dcurv) at the midpoints of edges (a, b) (K,) each."""
    nrm = c.normal[a] + c.normal[b]
    nrm = np.where((_dot(nrm, nrm) > 0)[:, None], nrm, c.normal[a])   # opposite ends: keep one
    nrm = _unit(nrm)
    # a tangent axis: the first end's d1 in this plane, else any axis across the normal
    pu = c.d1[a] - _dot(c.d1[a], nrm)[:, None] * nrm
    weak = _dot(pu, pu) < 1e-12
    if weak.any():
        axis = np.zeros((int(weak.sum()), 3))
        axis[np.arange(len(axis)), np.argmin(np.abs(nrm[weak]), axis=1)] = 1.0
        pu[weak] = _cross(axis, nrm[weak])
    pu = _unit(pu)
    pv = _cross(nrm, pu)
    # II(x, y) = sum over the ends of k1 (x.d1)(y.d1) + k2 (x.d2)(y.d2), halved
    ku = kuv = kv = 0.0
    for e in (a, b):
        u1, v1 = _dot(pu, c.d1[e]), _dot(pv, c.d1[e])
        u2, v2 = _dot(pu, c.d2[e]), _dot(pv, c.d2[e])
        ku = ku + 0.5 * (c.k1[e] * u1 * u1 + c.k2[e] * u2 * u2)
        kuv = kuv + 0.5 * (c.k1[e] * u1 * v1 + c.k2[e] * u2 * v2)
        kv = kv + 0.5 * (c.k1[e] * v1 * v1 + c.k2[e] * v2 * v2)
    k1, k2, d1, d2 = _diagonalize(ku, kuv, kv, pu, pv, nrm)
    dc = np.zeros((len(a), 4))
    for e in (a, b):
        x = np.stack([_dot(d1, c.d1[e]), _dot(d1, c.d2[e])], axis=1)   # new d1 in the end's frame
        y = np.stack([_dot(d2, c.d1[e]), _dot(d2, c.d2[e])], axis=1)   # new d2
        C = c.dcurv[e]
        dc += 0.5 * np.stack([_cubic(C, x, x, x), _cubic(C, x, x, y), _cubic(C, x, y, y), _cubic(C, y, y, y)],
                             axis=1)
    return k1, k2, d1, d2, nrm, dc


def _cubic(C: np.ndarray, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
    """The symmetric trilinear form with components C (K, 4) = [C111, C112, C122, C222] on
    2D vectors x, y, z (K, 2)."""
    x0, x1, y0, y1, z0, z1 = x[:, 0], x[:, 1], y[:, 0], y[:, 1], z[:, 0], z[:, 1]
    return (C[:, 0] * x0 * y0 * z0
            + C[:, 1] * (x0 * y0 * z1 + x0 * y1 * z0 + x1 * y0 * z0)
            + C[:, 2] * (x0 * y1 * z1 + x1 * y0 * z1 + x1 * y1 * z0)
            + C[:, 3] * x1 * y1 * z1)
