"""Compiled sweep-line candidates (``nprcli.visibility.sweep.candidate_pairs``): the pairs of
x-overlapping segments whose y ranges also meet, without materializing the others."""

from __future__ import annotations

import numba


@numba.njit(cache=True, nogil=True)
def overlapping(stop, ymin, ymax, i, j, out_i, out_j):
    """Fills out_i, out_j with sweep positions (i, j), i < j < stop[i], whose y ranges meet,
    from position (i, j) on, in sweep order; stops when they are full. Returns (pairs, the
    position to go on from)."""
    n = 0
    cap = out_i.shape[0]
    while i < stop.shape[0]:
        if j <= i:
            j = i + 1
        lo, hi = ymin[i], ymax[i]
        while j < stop[i]:
            if ymin[j] <= hi and lo <= ymax[j]:
                if n == cap:
                    return n, i, j
                out_i[n] = i
                out_j[n] = j
                n += 1
            j += 1
        i += 1
        j = 0
    return n, i, j
