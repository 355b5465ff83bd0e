"""SVG polyline points, formatted in one pass, give fmt_num's text for every number."""

import numpy as np
import pytest

from nprcli.marks.outline import fmt_num
from nprcli.output.svg import _points


def one_by_one(xy):
    return " ".join(f"{fmt_num(x)},{fmt_num(y)}" for x, y in xy)


def test_hard_numbers():
    xy = np.array([[-0.0, 0.0], [-0.004, 0.005], [0.015, 2.675], [-0.005, -0.0049999], [10.0, -10.5],
                   [1e5, -1e5], [-0.05, -0.1], [99.995, 0.994999], [-0.0, -0.004], [1.10, 20.0]])
    assert _points(xy) == one_by_one(xy)
    assert _points(xy[:1]) == "0,0"
    assert _points(np.zeros((0, 2))) == ""


@pytest.mark.parametrize("seed", range(5))
def test_random_numbers(seed):
    rng = np.random.default_rng(seed)
    for _ in range(100):
        n = int(rng.integers(1, 40))
        scale = 10.0 ** int(rng.integers(-3, 6))
        xy = rng.normal(size=(n, 2)) * scale
        xy[rng.random(n) < 0.2] = 0.0
        assert _points(xy) == one_by_one(xy)
        r = np.round(xy, int(rng.integers(0, 3)))
        assert _points(r) == one_by_one(r)


def test_non_finite_raises():
    with pytest.raises(ValueError):
        _points(np.array([[0.0, np.nan]]))
