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

from nprcli.mesh.curvature import Curvature, _across, _cross, _diagonalize, _dot, _project_C, _project_II, _unit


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
        pu[weak] = _across(nrm[weak])
    pu = _unit(pu)
    pv = _cross(nrm, pu)
    # II in (pu, pv): each end's diag(k1, k2) in its (d1, d2) frame, rotated there (as the
    # vertex tensors are into a face's frame), and halved
    ku = kuv = kv = 0.0
    for e in (a, b):
        r = (_dot(pu, c.d1[e]), _dot(pu, c.d2[e]), _dot(pv, c.d1[e]), _dot(pv, c.d2[e]))
        eu, euv, ev = _project_II(c.k1[e], 0.0, c.k2[e], r)
        ku, kuv, kv = ku + 0.5 * eu, kuv + 0.5 * euv, kv + 0.5 * ev
    k1, k2, d1, d2 = _diagonalize(ku, kuv, kv, pu, pv, nrm)
    dc = np.zeros((len(a), 4))
    for e in (a, b):   # C of each end in the new principal frame: the new d1, d2 in the end's
        dc += 0.5 * _project_C(c.dcurv[e], (_dot(d1, c.d1[e]), _dot(d1, c.d2[e]), _dot(d2, c.d1[e]),
                                            _dot(d2, c.d2[e])))
    return k1, k2, d1, d2, nrm, dc
