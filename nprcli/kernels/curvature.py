"""Compiled normal smoothing (``nprcli.mesh.curvature._smooth_corner_normals``): the same
rounds, one pass over the faces each, instead of gathers and a reduceat over every corner."""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def smooth_rounds(xyz, corner, own, inv_deg, rounds):
    """``rounds`` rounds of the one-ring averaging of group normals xyz (G, 3) (modified in
    place and returned): corner (F, 3) the group of each face corner, own (G,) 1 - corners of
    the group, inv_deg (G,) 1 / (1 + 2 corners). Each group's sum of its faces' corner sums
    starts at 0 and adds them in corner order, as numpy's bincount does."""
    g = xyz.shape[0]
    total = np.zeros((g, 3))
    for _ in range(rounds):
        total[:] = 0.0
        for f in range(corner.shape[0]):
            a, b, c = corner[f, 0], corner[f, 1], corner[f, 2]
            s0 = xyz[a, 0] + xyz[b, 0] + xyz[c, 0]
            s1 = xyz[a, 1] + xyz[b, 1] + xyz[c, 1]
            s2 = xyz[a, 2] + xyz[b, 2] + xyz[c, 2]
            for k in range(3):
                q = corner[f, k]
                total[q, 0] += s0
                total[q, 1] += s1
                total[q, 2] += s2
        for q in range(g):
            a0 = (own[q] * xyz[q, 0] + total[q, 0]) * inv_deg[q]
            a1 = (own[q] * xyz[q, 1] + total[q, 1]) * inv_deg[q]
            a2 = (own[q] * xyz[q, 2] + total[q, 2]) * inv_deg[q]
            length = np.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
            if length == 0:
                length = 1.0
            xyz[q, 0], xyz[q, 1], xyz[q, 2] = a0 / length, a1 / length, a2 / length
    return xyz
