"""The multi-level grid of the intersection search: every pair of overlapping boxes comes
out, exactly once, whatever the mix of box sizes; the pairs between two sides never hold two
boxes of one side."""

import numpy as np

from nprcli.lines.broad_phase import candidate_pairs, cross_candidate_pairs, min_base


def _boxes(n: int, seed: int, decades: float = 3.0, flat: bool = False):
    """(3, n) low and high corners of boxes of sizes spread over ``decades``, some as long as
    the scene (a big face's box), ``flat`` ones lying in one plane (an axis-aligned face)."""
    rng = np.random.default_rng(seed)
    size = 10 ** rng.uniform(-decades, 0, (1, n)) * rng.uniform(0.2, 1.0, (3, n))
    if flat:
        size[rng.integers(0, 3, n), np.arange(n)] = 0.0
    lo = rng.uniform(-1, 1, (3, n))
    return lo, lo + size


def _overlapping(lo, hi, pad=0.0):
    """The set of pairs (i < j) whose boxes, grown by pad, overlap, by testing all pairs."""
    a, b = lo - pad, hi + pad
    meet = np.ones((lo.shape[1], lo.shape[1]), bool)
    for c in range(3):
        meet &= (a[c][:, None] <= b[c][None, :]) & (a[c][None, :] <= b[c][:, None])
    i, j = np.nonzero(np.triu(meet, 1))
    return set(zip(i.tolist(), j.tolist()))


def _found(chunks, lo, hi, pad=0.0):
    pairs = [(min(a, b), max(a, b)) for i, j in chunks for a, b in zip(i.tolist(), j.tolist())]
    assert all(a != b for a, b in pairs)
    assert len(pairs) == len(set(pairs)), "a pair came out twice"
    truth = _overlapping(lo, hi, pad)
    return {p for p in pairs if p in truth}


def _grid(lo, hi, cells: float):
    """(base, origin) for boxes of a scene: level-0 cell of ``cells`` times the median extent."""
    scene_lo, scene_hi = lo.min(axis=1), hi.max(axis=1)
    base = max(cells * float(np.median((hi - lo).max(axis=0))), min_base(scene_lo, scene_hi))
    return base, scene_lo - base


def test_every_overlapping_pair_once_over_mixed_sizes():
    for seed, decades, flat, cells, pad in ((1, 3.0, False, 1.0, 0.0), (2, 2.0, True, 0.5, 1e-4),
                                           (3, 0.5, False, 2.0, 0.0), (4, 3.0, True, 1.0, 0.0)):
        lo, hi = _boxes(1200, seed, decades, flat)
        base, origin = _grid(lo, hi, cells)
        truth = _overlapping(lo, hi, pad)
        got = _found(candidate_pairs(lo, hi, base, origin, pad), lo, hi, pad)
        assert got == truth, (seed, len(truth - got))


def test_a_few_huge_boxes_among_many_small_ones():
    rng = np.random.default_rng(9)
    lo, hi = _boxes(3000, 5, decades=0.3)
    lo, hi = lo * 0.05, hi * 0.05                       # dense small boxes near the origin
    big_lo = rng.uniform(-0.2, 0.0, (3, 12))
    lo, hi = np.hstack([lo, big_lo]), np.hstack([hi, big_lo + rng.uniform(0.1, 0.4, (3, 12))])
    base, origin = _grid(lo, hi, 1.0)
    assert _found(candidate_pairs(lo, hi, base, origin), lo, hi) == _overlapping(lo, hi)


def test_pairs_between_two_sides_only():
    lo, hi = _boxes(1500, 6, decades=2.5, flat=True)
    side = np.random.default_rng(7).random(lo.shape[1]) < 0.3
    base, origin = _grid(lo, hi, 1.0)
    got = _found(cross_candidate_pairs(lo, hi, side, base, origin), lo, hi)
    truth = {(i, j) for i, j in _overlapping(lo, hi) if side[i] != side[j]}
    assert got == truth
    for i, j in cross_candidate_pairs(lo, hi, side, base, origin):
        assert not side[i].any() and side[j].all()     # side 0 first
