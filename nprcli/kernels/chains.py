"""Compiled chain walk (``nprcli.lines.chains.chain_segments``): the same chains in the same
order, without a Python loop over the segments."""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def walk_chains(partner, n):
    """Chains of n segments linked through ``partner`` (2n,) (the segment end joined to each
    end, -1 at none): (segments in chain order (n,), flipped (n,), chain lengths (C,), closed
    (C,)). Chains start at free ends in ascending order, then at the unvisited segments."""
    visited = np.zeros(n, np.bool_)
    order = np.empty(n, np.int64)
    flip = np.empty(n, np.bool_)
    lengths = np.empty(n, np.int64)
    closed = np.empty(n, np.bool_)
    m = c = 0
    for phase in range(2):
        for x in range(2 * n if phase == 0 else n):
            start = x if phase == 0 else 2 * x
            if phase == 0 and partner[x] >= 0:
                continue
            if visited[start >> 1]:
                continue
            inc = start
            first = m
            is_closed = False
            while True:
                s = inc >> 1
                visited[s] = True
                order[m] = s
                flip[m] = (inc & 1) == 1
                m += 1
                nxt = partner[inc ^ 1]
                if nxt < 0:
                    break
                if visited[nxt >> 1]:
                    is_closed = nxt == start
                    break
                inc = nxt
            lengths[c] = m - first
            closed[c] = is_closed
            c += 1
    return order, flip, lengths[:c].copy(), closed[:c].copy()
