"""Stylized edges by turning angle: the left / straight / right rule, its sign convention,
curve geometry, seeded randomness, and the style option end to end."""

import math

import numpy as np
import pytest

from nprcli.marks.turning import (
    LEFT,
    RIGHT,
    STRAIGHT,
    apply_turning,
    choose,
    classify,
    left_normal,
    shape_polyline,
    subdivide,
)
from nprcli.style.schema import StrokeShape, parse_style
from tests.support import npr, npr_process


def turn_polyline(*turns_deg, seg=10.0):
    """Polyline heading +x whose successive edges turn by the given angles (degrees)."""
    pts = [np.zeros(2)]
    a = 0.0
    for t in (0.0,) + turns_deg:
        a += math.radians(t)
        pts.append(pts[-1] + seg * np.array([math.cos(a), math.sin(a)]))
    return np.array(pts)


def test_rule_on_constructed_polylines():
    d = 45.0  # cos d = 0.707
    # E1.E2 = cos(turn): 10 deg -> 0.98 (> cos d): rightward; 90 -> 0: straight;
    # 170 -> -0.98 (< -cos d): leftward; 44 / 46 and 134 / 136 sit either side of the thresholds
    xy = turn_polyline(10, 90, 170, -10, -170, 44, 46, 134, 136)
    got = classify(xy, d).tolist()
    assert got == [RIGHT, STRAIGHT, LEFT, RIGHT, LEFT, RIGHT, STRAIGHT, STRAIGHT, LEFT, STRAIGHT]
    # the last edge of an open stroke has no E2: straight
    assert got[-1] == STRAIGHT
    # other thresholds
    assert classify(turn_polyline(30), 20.0).tolist() == [STRAIGHT, STRAIGHT]
    assert classify(turn_polyline(30), 40.0).tolist() == [RIGHT, STRAIGHT]
    # mirror symmetric: the dot product does not see the turn direction
    np.testing.assert_array_equal(classify(turn_polyline(10, 170, 90), d), classify(turn_polyline(-10, -170, -90), d))


def test_closed_loop_wraps():
    sq = np.array([[0, 0], [10, 0], [10, 10], [0, 10], [0, 0]], float)  # 90 degree corners
    assert classify(sq, 45.0, closed=True).tolist() == [STRAIGHT] * 4
    tri = np.array([[0, 0], [10, 0], [5, 1], [0, 0]], float)  # hairpins
    assert classify(tri, 45.0, closed=True)[-1] == LEFT or classify(tri, 45.0, closed=True)[-1] == STRAIGHT
    assert classify(sq, 45.0, closed=False)[-1] == STRAIGHT


def test_sign_convention_is_screen_left_in_y_down_images():
    np.testing.assert_allclose(left_normal(np.array([1.0, 0.0])), [0.0, -1.0])  # heading right: up
    np.testing.assert_allclose(left_normal(np.array([0.0, 1.0])), [1.0, 0.0])   # heading down: right
    edge = np.array([[0.0, 0.0], [20.0, 0.0]])
    for side, sign in ((LEFT, -1.0), (RIGHT, 1.0)):
        xy, = shape_polyline(edge, np.array([side]), 0.25)
        mid = xy[len(xy) // 2]
        assert sign * mid[1] == pytest.approx(5.0, abs=0.3)  # bulge height = bulge * length
        assert (sign * xy[1:-1, 1] > 0).all()
    xy, = shape_polyline(edge, np.array([STRAIGHT]), 0.25)
    np.testing.assert_array_equal(xy, edge)


def test_curve_geometry_and_attributes():
    xy = turn_polyline(10, 90, 170, seg=30.0)
    shape = classify(xy, 45.0)
    w = np.array([1.0, 2.0, 3.0, 4.0, 5.0])
    c = np.tile(np.linspace(0, 1, 5)[:, None], (1, 3))
    out, w2, c2 = shape_polyline(xy, shape, 0.2, w, c)
    # original vertices kept; curved edges sampled with ~2 px chords, straight ones one chord
    for p in xy:
        assert np.hypot(*(out - p).T).min() < 1e-9
    chords = np.hypot(*np.diff(out, axis=0).T)
    assert ((chords <= 2.5) | np.isclose(chords, 30.0)).all()
    assert np.isclose(chords, 30.0).sum() == (shape == STRAIGHT).sum()
    assert w2.min() >= 1.0 and w2.max() <= 5.0 and (np.diff(w2) >= -1e-12).all()
    assert c2.shape == (len(out), 3)
    # subdivision of long edges
    sub, = subdivide(np.array([[0.0, 0.0], [100.0, 0.0]]), 12.0)
    assert len(sub) == 10 and np.allclose(np.diff(sub[:, 0]), 100.0 / 9)  # ceil(100 / 12) pieces


def test_randomness_is_seeded():
    xy = turn_polyline(*([5.0] * 60))
    base = classify(xy, 45.0)
    assert (base[:-1] == RIGHT).all()
    np.testing.assert_array_equal(choose(xy, 45.0, 0.0, np.random.default_rng(1)), base)
    a = choose(xy, 45.0, 0.6, np.random.default_rng(7))
    b = choose(xy, 45.0, 0.6, np.random.default_rng(7))
    c = choose(xy, 45.0, 0.6, np.random.default_rng(8))
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert set(a.tolist()) == {LEFT, STRAIGHT, RIGHT}
    spec = StrokeShape(angle=45.0, randomness=0.5, seed=3)
    w, col = np.ones(len(xy)), np.zeros((len(xy), 3))
    r1 = apply_turning(xy, w, col, spec, np.random.default_rng([0, 0, 1]))
    r2 = apply_turning(xy, w, col, spec, np.random.default_rng([0, 0, 1]))
    np.testing.assert_array_equal(r1[0], r2[0])


def test_style_option_parses_and_validates():
    s = parse_style("line_sets:\n  - stroke_shape: {type: turning, angle: 30, randomness: 0.2}\n", "s.yaml")
    sh = s.line_sets[0].stroke_shape
    assert (sh.type, sh.angle, sh.randomness) == ("turning", 30.0, 0.2)
    from nprcli.errors import StyleError
    with pytest.raises(StyleError, match="angle"):
        parse_style("line_sets:\n  - stroke_shape: {angle: 120}\n", "s.yaml")


def test_curves_in_svg_polylines_and_png(tmp_path, small_sphere_obj):
    style = tmp_path / "s.yaml"
    style.write_text("line_sets:\n  - thickness: 2\n    simplify: 2\n"
                     "    stroke_shape: {type: turning, angle: 45, randomness: 0.3, bulge: 0.2}\n")
    plain = tmp_path / "p.yaml"
    plain.write_text("line_sets:\n  - thickness: 2\n    simplify: 2\n")
    # "a" in a process of its own: the same seed gives the same bytes across processes
    for name, st, run in (("a", style, npr_process), ("b", style, npr), ("p", plain, npr)):
        run("render", small_sphere_obj, "-o", tmp_path / f"{name}.svg", "-o", tmp_path / f"{name}.png",
            "--style", st, "--size", "200x200", "--seed", 1, check=True)
    a, p = (tmp_path / "a.svg").read_text(), (tmp_path / "p.svg").read_text()
    assert a == (tmp_path / "b.svg").read_text()
    assert "<polyline" in a or "<polygon" in a  # constant width: plotter-friendly polylines
    count = lambda svg: sum(len(seg.split()) for seg in svg.split('points="')[1:])
    assert count(a) > count(p)  # curves are sampled geometry
    assert (tmp_path / "a.png").read_bytes() == (tmp_path / "b.png").read_bytes()
