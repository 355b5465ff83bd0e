"""Exact distance from points to the nearest segment of sampled polylines: a k-d tree of the
samples proposes segments, the segments give the distance."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from nprcli.compare.sampling import Samples

_ROUNDS = (4, 16, 64)  # samples looked at per point; the later rounds only where needed
_CHUNK = 200_000  # points per query, to bound memory on large drawings


def segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from points p (..., 2) to segments a-b (..., 2) (a == b: to the point)."""
    abx, aby = b[..., 0] - a[..., 0], b[..., 1] - a[..., 1]
    apx, apy = p[..., 0] - a[..., 0], p[..., 1] - a[..., 1]
    den = abx * abx + aby * aby
    t = np.clip((apx * abx + apy * aby) / np.where(den > 0, den, 1.0), 0.0, 1.0)
    return np.hypot(apx - t * abx, apy - t * aby)


def _estimate(tree: cKDTree, other: Samples, p: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """(U,) distances from p (U, 2) to the segments of the k nearest samples, and (U,) whether a
    segment none of them lies on may be nearer: the nearest segment has a sample within
    d + step / 2, so the answer is sure once the k-th sample is farther than that."""
    k = min(k, len(other))
    near, idx = tree.query(p, k=k)
    near, idx = near.reshape(len(p), k), idx.reshape(len(p), k)
    seg = other.segment[idx]
    # a sample is a point of the line too: identical lines give exactly 0
    d = np.minimum(near[:, 0], segment_distance(p[:, None, :], other.seg0[seg], other.seg1[seg]).min(axis=1))
    unsure = near[:, -1] <= d + other.step / 2 if k < len(other) else np.zeros(len(p), bool)
    return d, unsure


def _ball(tree: cKDTree, other: Samples, p: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Exact distances for the few points p (U, 2) still unsure: every segment with a sample
    within d + step / 2 is tried."""
    hits = tree.query_ball_point(p, d + other.step / 2)
    counts = np.fromiter((len(h) for h in hits), np.int64, len(hits))
    idx = np.fromiter((i for h in hits for i in h), np.int64, int(counts.sum()))
    owner = np.repeat(np.arange(len(p)), counts)
    seg = other.segment[idx]
    out = d.copy()
    np.minimum.at(out, owner, segment_distance(p[owner], other.seg0[seg], other.seg1[seg]))
    return out


def _nearest(tree: cKDTree, other: Samples, p: np.ndarray) -> np.ndarray:
    d, unsure = _estimate(tree, other, p, _ROUNDS[0])
    for k in _ROUNDS[1:]:
        if not unsure.any():
            return d
        todo = np.flatnonzero(unsure)
        d2, unsure2 = _estimate(tree, other, p[todo], k)
        d[todo] = np.minimum(d[todo], d2)
        unsure[todo] = unsure2
    if unsure.any():
        d[unsure] = _ball(tree, other, p[unsure], d[unsure])
    return d


def nearest_distance(points: np.ndarray, other: Samples) -> np.ndarray:
    """(M,) distance in px from each of points (M, 2) to the polylines ``other`` samples (inf if
    there are none)."""
    if len(other) == 0:
        return np.full(len(points), np.inf)
    tree = cKDTree(other.points, balanced_tree=False, compact_nodes=False)
    return np.concatenate([_nearest(tree, other, points[lo:lo + _CHUNK])
                           for lo in range(0, len(points), _CHUNK)] or [np.zeros(0)])
