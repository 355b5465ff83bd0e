"""Comparing two drawings geometrically: per layer and line type, every line of each is looked
for in the other, both ways.

Each line of A is sampled every 0.1 px; each sample's distance to the nearest line of B of the
same layer and type is exact (to B's segments), and the same for B. The largest distance is the
deviation (a symmetric Hausdorff distance), the length-weighted mean the mean deviation; the
length of A farther than the tolerance from B is missing, B's from A extra. Two drawings match
when no line is farther than the tolerance from its counterpart.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from nprcli.compare import DEFAULT_TOLERANCE
from nprcli.compare.lines import ANY_TYPE, DrawingLines, LayerLines
from nprcli.compare.matching import pair_layers
from nprcli.compare.nearest import nearest_distance
from nprcli.compare.sampling import STEP, Samples, sample
from nprcli.compare.styling import StyleDifference, layer_differences, meta_differences, page_differences

TREE_STEP = 1.0  # px between the samples that propose nearest segments (distances are to segments)


@dataclass
class GroupFigures:
    """The figures of one layer and line type, in px (deviation inf: no counterpart at all)."""

    layer: str
    type: str
    length_a: float
    length_b: float
    max_deviation: float
    mean_deviation: float
    missing_length: float
    extra_length: float

    def to_dict(self) -> dict:
        return {k: _finite(v) for k, v in self.__dict__.items()}


@dataclass
class Comparison:
    """The result of :func:`compare`.

    a, b: the drawings' names; tolerance px; groups: figures per layer and line type, with
    totals over them as properties (``max_deviation``, ``missing_length``, ...); style:
    styling differences (never geometry); meta: metadata that differs; size: the larger page
    (width, height) px; check_style: whether styling counts for ``match``. For the overlay:
    points_a (M, 2) px, far_a (M,) whether each is farther than the tolerance from B; the same
    for B.
    """

    a: str
    b: str
    tolerance: float
    groups: list[GroupFigures]
    style: list[StyleDifference]
    meta: dict
    size: tuple[float, float]
    mean_deviation: float
    check_style: bool = False
    points_a: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)), repr=False)
    far_a: np.ndarray = field(default_factory=lambda: np.zeros(0, bool), repr=False)
    points_b: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)), repr=False)
    far_b: np.ndarray = field(default_factory=lambda: np.zeros(0, bool), repr=False)

    @property
    def max_deviation(self) -> float:
        return max((g.max_deviation for g in self.groups), default=0.0)

    @property
    def missing_length(self) -> float:
        return sum(g.missing_length for g in self.groups)

    @property
    def extra_length(self) -> float:
        return sum(g.extra_length for g in self.groups)

    @property
    def length_a(self) -> float:
        return sum(g.length_a for g in self.groups)

    @property
    def length_b(self) -> float:
        return sum(g.length_b for g in self.groups)

    @property
    def geometry_match(self) -> bool:
        return self.max_deviation <= self.tolerance

    @property
    def match(self) -> bool:
        """Geometry within the tolerance (and no styling difference, with check_style)."""
        return self.geometry_match and not (self.check_style and self.style)

    def to_dict(self) -> dict:
        """The figures as JSON-ready values (a deviation without any counterpart is None)."""
        totals = ("max_deviation", "mean_deviation", "missing_length", "extra_length", "length_a", "length_b")
        return {"a": self.a, "b": self.b, "tolerance": self.tolerance, "match": self.match,
                "geometry_match": self.geometry_match, **{k: _finite(getattr(self, k)) for k in totals},
                "groups": [g.to_dict() for g in self.groups], "style": [s.to_dict() for s in self.style],
                "check_style": self.check_style, "meta": self.meta}


def _finite(v):
    if isinstance(v, float):
        return round(v, 4) if math.isfinite(v) else None
    return v


@dataclass
class _Side:
    """One drawing's samples of a group and their distances (M,) px to the other's lines."""

    samples: Samples
    dist: np.ndarray


def _by_type(layer: LayerLines | None, merge_types: bool) -> dict[str, list[np.ndarray]]:
    out: dict[str, list[np.ndarray]] = {}
    if layer is not None:
        for xy, kind in zip(layer.polylines, layer.types):
            out.setdefault(ANY_TYPE if merge_types else kind, []).append(xy)
    return out


def _same(pa: list[np.ndarray], pb: list[np.ndarray]) -> bool:
    return len(pa) == len(pb) and all(np.array_equal(x, y) for x, y in zip(pa, pb))


def _group(pa: list[np.ndarray], pb: list[np.ndarray], step: float) -> tuple[_Side, _Side]:
    """Both sides of one layer and type from the polylines of A and of B."""
    sa, sb = sample(pa, step), sample(pb, step)
    if _same(pa, pb):  # a passing golden test, mostly
        return _Side(sa, np.zeros(len(sa))), _Side(sb, np.zeros(len(sb)))
    tree_step = max(step, TREE_STEP)
    return (_Side(sa, nearest_distance(sa.points, sample(pb, tree_step))),
            _Side(sb, nearest_distance(sb.points, sample(pa, tree_step))))


def _mean_deviation(sides: list[_Side]) -> float:
    """Length-weighted mean distance of the samples that have a counterpart (inf if none has)."""
    d = np.concatenate([s.dist for s in sides])
    w = np.concatenate([s.samples.weight for s in sides])
    ok = np.isfinite(d)
    if not len(d):
        return 0.0
    if not ok.any():
        return math.inf
    d, w = d[ok], w[ok]
    return float((d * w).sum() / w.sum()) if w.sum() > 0 else float(d.mean())


def _figures(layer: str, kind: str, a: _Side, b: _Side, tolerance: float) -> GroupFigures:
    d = np.concatenate([a.dist, b.dist])
    return GroupFigures(layer, kind, float(a.samples.weight.sum()), float(b.samples.weight.sum()),
                        float(d.max()) if len(d) else 0.0, _mean_deviation([a, b]),
                        float(a.samples.weight[a.dist > tolerance].sum()),
                        float(b.samples.weight[b.dist > tolerance].sum()))


def _stack(parts: list[np.ndarray], shape: tuple, dtype=np.float64) -> np.ndarray:
    return np.concatenate(parts) if parts else np.zeros(shape, dtype)


def compare(a: DrawingLines, b: DrawingLines, tolerance: float = DEFAULT_TOLERANCE, *,
            check_style: bool = False, step: float = STEP) -> Comparison:
    """Compare the lines of two drawings (see the module docstring). Line types are compared
    separately when both files record them (JSON); otherwise a layer's lines are one group.
    Layers pair by name, then in order (see :func:`~nprcli.compare.matching.pair_layers`).
    ``step`` px: how densely lines are sampled."""
    merge_types = a.format != "json" or b.format != "json"
    groups: list[GroupFigures] = []
    style = page_differences(a, b)
    sides_a: list[_Side] = []
    sides_b: list[_Side] = []
    for la, lb in pair_layers(a.layers, b.layers):
        style += layer_differences(la, lb)
        ta, tb = _by_type(la, merge_types), _by_type(lb, merge_types)
        for kind in list(ta) + [k for k in tb if k not in ta]:
            side_a, side_b = _group(ta.get(kind, []), tb.get(kind, []), step)
            sides_a.append(side_a)
            sides_b.append(side_b)
            groups.append(_figures((la or lb).name, kind, side_a, side_b, tolerance))
    return Comparison(
        a.source, b.source, tolerance, groups, style, meta_differences(a, b),
        (max(a.width, b.width), max(a.height, b.height)), _mean_deviation(sides_a + sides_b) if groups else 0.0,
        check_style,
        points_a=_stack([s.samples.points for s in sides_a], (0, 2)),
        far_a=_stack([s.dist > tolerance for s in sides_a], (0,), bool),
        points_b=_stack([s.samples.points for s in sides_b], (0, 2)),
        far_b=_stack([s.dist > tolerance for s in sides_b], (0,), bool))
