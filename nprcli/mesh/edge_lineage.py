"""Which edges of a refined mesh lie on given edges of the mesh it was refined from.

Refinement (mesh/refine) keeps the parent's vertex ids and appends new vertices; an edge it
splits becomes a run of edges through new midpoints, each of which lies on no other edge of the
run's kind. So, among the refined edges of a set that refinement carried over (creases, say),
those joined through new vertices form one run per parent edge, and the run's two old-vertex
ends name that parent.
"""

from __future__ import annotations

import numpy as np

from nprcli.lines.chains import edge_chains


def descends_from(refined: np.ndarray, n_parent_vertices: int, parents: np.ndarray) -> np.ndarray:
    """(M,) bool: refined edge m (refined (M, 2) vertex ids, a subset of the parent set's
    descendants) lies on one of ``parents`` (K, 2), edges of the parent mesh (its first
    ``n_parent_vertices`` vertices)."""
    m = len(refined)
    if m == 0 or len(parents) == 0:
        return np.zeros(m, bool)
    old = refined < n_parent_vertices
    # old vertices made unique per edge end, so runs join through new vertices only
    unique_ids = refined.max(initial=0) + 1 + np.arange(2 * m).reshape(m, 2)
    run = edge_chains(np.where(old, unique_ids, refined))
    n_runs = int(run.max()) + 1
    lo = np.full(n_runs, np.iinfo(np.int64).max)
    hi = np.full(n_runs, -1)
    ends = np.where(old, refined, -1)
    for k in range(2):
        has = ends[:, k] >= 0
        np.minimum.at(lo, run[has], ends[has, k])
        np.maximum.at(hi, run[has], ends[has, k])
    key = lambda a, b: a * (n_parent_vertices + 1) + b  # noqa: E731
    parent_keys = np.sort(key(parents.min(axis=1), parents.max(axis=1)))
    whole = hi >= 0   # a run with no old end cannot happen; keep it rather than lose a line
    run_key = key(np.where(whole, lo, 0), np.where(whole, hi, 0))
    pos = np.minimum(np.searchsorted(parent_keys, run_key), len(parent_keys) - 1)
    return (~whole | (parent_keys[pos] == run_key))[run]
