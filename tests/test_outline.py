import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st
from PIL import Image, ImageDraw

from nprcli.marks.outline import fmt_num, polygons_to_svg_path, stroke_polygons

# ---------------------------------------------------------------- helpers

def signed_area(poly):
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def union_area_raster(polys, scale=8):
    """Area of the union of polygons (px^2), by Pillow rasterisation."""
    allp = np.vstack(polys)
    lo = np.floor(allp.min(axis=0)) - 2
    hi = np.ceil(allp.max(axis=0)) + 2
    size = ((hi - lo) * scale).astype(int) + 1
    img = Image.new("L", tuple(size), 0)
    dr = ImageDraw.Draw(img)
    for q in polys:
        dr.polygon([tuple(v) for v in ((q - lo) * scale).tolist()], fill=255)
    return np.count_nonzero(np.asarray(img)) / scale**2


def is_simple(poly, eps=1e-9):
    """True if no two non-adjacent edges properly intersect."""
    a = poly
    b = np.roll(poly, -1, axis=0)
    n = len(a)
    if n < 4:
        return True

    def orient(p, q, r):
        return (q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1]) - (
            q[..., 1] - p[..., 1]
        ) * (r[..., 0] - p[..., 0])

    i, j = np.triu_indices(n, k=2)
    keep = ~((i == 0) & (j == n - 1))
    i, j = i[keep], j[keep]
    p1, p2, q1, q2 = a[i], b[i], a[j], b[j]
    scale = max(1.0, float(np.abs(poly).max()))
    e = eps * scale * scale
    o1 = orient(p1, p2, q1)
    o2 = orient(p1, p2, q2)
    o3 = orient(q1, q2, p1)
    o4 = orient(q1, q2, p2)
    cross = ((o1 > e) & (o2 < -e) | (o1 < -e) & (o2 > e)) & (
        (o3 > e) & (o4 < -e) | (o3 < -e) & (o4 > e)
    )
    return not cross.any()


def check_polys(polys):
    signs = set()
    for q in polys:
        assert q.ndim == 2 and q.shape[1] == 2 and q.dtype == np.float64
        assert len(q) >= 3
        assert np.isfinite(q).all()
        assert is_simple(q), "self-intersecting polygon"
        a = signed_area(q)
        if abs(a) > 1e-9:
            signs.add(a > 0)
    assert len(signs) <= 1, "mixed orientations"
    # documented orientation: negative shoelace area (CCW on a y-down screen)
    assert signs <= {False}


def rasterize(polys, shape, scale):
    """Pillow fill of every polygon into one mask.

    Pillow (>= 10) truncates vertex coordinates to integers and fills pixels
    whose integer coordinate lies inside or on the boundary, so +0.5 turns
    truncation into rounding: mask pixel (i, j) samples point (j, i)/scale.
    """
    img = Image.new("L", (shape[1] * scale, shape[0] * scale), 0)
    dr = ImageDraw.Draw(img)
    for q in polys:
        dr.polygon([tuple(v) for v in (q * scale + 0.5).tolist()], fill=255)
    return np.asarray(img) > 127


def capsule_inside(X, Y, c0, c1, r0, r1):
    """Exact test: is (X, Y) within r(t) of c(t) for some t in [0, 1]?

    min_t |p - c(t)| - r(t) is convex in t; its minimiser satisfies
    cos(angle(p - c(t), u)) = a with a = (r0 - r1)/d, giving t* in closed form.
    """
    D = c1 - c0
    d = math.hypot(*D)
    qx, qy = X - c0[0], Y - c0[1]
    if d == 0 or abs(r0 - r1) >= d:
        i0 = qx * qx + qy * qy <= r0 * r0
        i1 = (X - c1[0]) ** 2 + (Y - c1[1]) ** 2 <= r1 * r1
        return i0 | i1
    u = D / d
    a = (r0 - r1) / d
    s = qx * u[0] + qy * u[1]
    h = np.abs(qx * u[1] - qy * u[0])
    t = np.clip((s - a * h / math.sqrt(1 - a * a)) / d, 0.0, 1.0)
    ex = qx - t * D[0]
    ey = qy - t * D[1]
    r = r0 + t * (r1 - r0)
    return ex * ex + ey * ey <= r * r


def distance_field(points, widths, closed, shape, scale, samples=0):
    """Brute force: fine pixel inside if |p - c(t)| <= r(t) for some segment, t.

    samples=0 uses the exact minimiser over t, otherwise t is sampled densely.
    """
    P = np.asarray(points, float)
    R = np.asarray(widths, float) / 2
    if closed:
        P = np.vstack([P, P[:1]])
        R = np.append(R, R[0])
    H, W = shape[0] * scale, shape[1] * scale
    inside = np.zeros((H, W), dtype=bool)
    ts = np.linspace(0.0, 1.0, max(samples, 2))
    for k in range(len(P) - 1):
        rmax = max(R[k], R[k + 1])
        if rmax <= 0:
            continue
        lo = np.floor((np.minimum(P[k], P[k + 1]) - rmax) * scale).astype(int) - 1
        hi = np.ceil((np.maximum(P[k], P[k + 1]) + rmax) * scale).astype(int) + 2
        x0, y0 = max(lo[0], 0), max(lo[1], 0)
        x1, y1 = min(hi[0], W), min(hi[1], H)
        if x0 >= x1 or y0 >= y1:
            continue
        X, Y = np.meshgrid(np.arange(x0, x1) / scale, np.arange(y0, y1) / scale)
        if samples:
            sub = np.zeros(X.shape, dtype=bool)
            for t in ts:
                c = P[k] + t * (P[k + 1] - P[k])
                r = R[k] + t * (R[k + 1] - R[k])
                sub |= (X - c[0]) ** 2 + (Y - c[1]) ** 2 <= r * r
        else:
            sub = capsule_inside(X, Y, P[k], P[k + 1], R[k], R[k + 1])
        inside[y0:y1, x0:x1] |= sub
    return inside


def coverage_mismatch(points, widths, closed=False, shape=(100, 100), scale=16):
    """Fraction of ink where Pillow's raster of the polygons differs from the
    brute-force distance field (16x supersampling: Pillow's fill is ~0.5
    sample too generous along every edge, which must stay well below 1%)."""
    # off-grid shift so that no sample lies exactly on an axis-aligned edge
    points = np.asarray(points, dtype=np.float64) + 0.137
    polys = stroke_polygons(points, widths, closed=closed, tolerance=0.02)
    check_polys(polys)
    got = rasterize(polys, shape, scale)
    want = distance_field(points, widths, closed, shape, scale)
    ink = want.sum()
    assert ink > 0
    return np.count_nonzero(got ^ want) / ink


# ---------------------------------------------------------------- areas

@pytest.mark.parametrize("w,L", [(4.0, 50.0), (10.0, 30.0), (1.0, 80.0)])
def test_straight_round_area(w, L):
    pts = np.array([[10.0, 20.0], [10.0 + L * 0.6, 20.0 + L * 0.8]])
    polys = stroke_polygons(pts, [w, w], cap="round", tolerance=0.01)
    assert len(polys) == 1
    check_polys(polys)
    want = L * w + math.pi * (w / 2) ** 2
    assert abs(abs(signed_area(polys[0])) - want) / want < 0.01


@pytest.mark.parametrize("w,L", [(4.0, 50.0), (10.0, 30.0)])
def test_straight_butt_and_square_area(w, L):
    pts = np.array([[0.0, 0.0], [L / 2, 0.0], [L, 0.0]])
    (poly,) = stroke_polygons(pts, np.full(3, w), cap="butt")
    check_polys([poly])
    assert abs(abs(signed_area(poly)) - L * w) / (L * w) < 0.01
    (poly,) = stroke_polygons(pts, np.full(3, w), cap="square")
    check_polys([poly])
    want = (L + w) * w
    assert abs(abs(signed_area(poly)) - want) / want < 0.01


def test_smooth_curve_is_few_polygons():
    t = np.linspace(0, math.pi / 3, 200)
    pts = np.column_stack([50 + 40 * np.cos(t), 50 + 40 * np.sin(t)])
    polys = stroke_polygons(pts, np.full(len(t), 4.0))
    assert len(polys) == 1
    check_polys(polys)
    want = 40 * math.pi / 3 * 4 + math.pi * 4
    assert abs(abs(signed_area(polys[0])) - want) / want < 0.01


# ---------------------------------------------------------------- raster vs. distance field

def _turn(deg, w=8.0):
    p0 = np.array([20.0, 50.0])
    p1 = np.array([75.0, 50.0])
    # direction after turning by `deg` degrees (left turn in y-down frame)
    d = np.array([math.cos(math.radians(deg)), -math.sin(math.radians(deg))])
    p2 = p1 + 50 * d
    return np.array([p0, p1, p2]), np.full(3, w)


CASES = {
    "turn170": _turn(170),
    "turn180": _turn(180, w=10.0),
    "turn170_varying": (_turn(170)[0], np.array([2.0, 12.0, 4.0])),
    "zigzag_thick": (
        np.column_stack([np.arange(15, 86, 3.0), 50 + 3 * (-1.0) ** np.arange(24)]),
        np.full(24, 12.0),
    ),
    "zigzag_varying": (
        np.column_stack([np.arange(15, 86, 2.0), 50 + 4 * (-1.0) ** np.arange(36)]),
        2 + 10 * np.abs(np.sin(np.linspace(0, 3, 36))),
    ),
    "tapered_spiral": (
        np.column_stack([
            50 + np.linspace(2, 40, 300) * np.cos(np.linspace(0, 6 * math.pi, 300)),
            50 + np.linspace(2, 40, 300) * np.sin(np.linspace(0, 6 * math.pi, 300)),
        ]),
        8.0 * np.sin(np.linspace(0, math.pi, 300)),
    ),
    "thick_tight_arc": (
        np.column_stack([
            50 + 6 * np.cos(np.linspace(0, 1.5 * math.pi, 40)),
            50 + 6 * np.sin(np.linspace(0, 1.5 * math.pi, 40)),
        ]),
        np.full(40, 16.0),
    ),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_raster_matches_distance_field(name):
    pts, w = CASES[name]
    assert coverage_mismatch(pts, w) < 0.01


def test_closed_square_loop():
    pts = np.array([[20.0, 20], [80, 20], [80, 80], [20, 80]])
    assert coverage_mismatch(pts, np.full(4, 8.0), closed=True) < 0.01
    # the hole of the loop stays empty
    polys = stroke_polygons(pts, np.full(4, 8.0), closed=True)
    img = rasterize(polys, (100, 100), 1)
    assert not img[30:70, 30:70].any()
    assert img[20, 50] and img[50, 80]


def test_closed_circle():
    t = np.linspace(0, 2 * math.pi, 64, endpoint=False)
    pts = np.column_stack([50 + 30 * np.cos(t), 50 + 30 * np.sin(t)])
    assert coverage_mismatch(pts, np.full(64, 6.0), closed=True) < 0.01
    polys = stroke_polygons(pts, np.full(64, 6.0), closed=True)
    img = rasterize(polys, (100, 100), 1)
    assert not img[35:65, 35:65].any()


@pytest.mark.parametrize("seed", range(6))
def test_random_polylines_match_distance_field(seed):
    rng = np.random.default_rng(seed)
    n = rng.integers(2, 12)
    pts = rng.uniform(15, 85, size=(n, 2))
    w = rng.uniform(0, 12, size=n)
    assert coverage_mismatch(pts, w, closed=bool(seed % 2)) < 0.01


# ---------------------------------------------------------------- degenerate input

def test_taper_to_zero_no_nan():
    pts = np.array([[10.0, 10], [30, 12], [50, 10], [70, 30]])
    polys = stroke_polygons(pts, [0.0, 6.0, 3.0, 0.0])
    check_polys(polys)
    assert polys


def test_single_point_and_duplicates():
    (disk,) = stroke_polygons([[5.0, 5.0]], [4.0], tolerance=0.01)
    check_polys([disk])
    assert abs(abs(signed_area(disk)) - math.pi * 4) / (math.pi * 4) < 0.02
    polys = stroke_polygons([[5.0, 5.0]] * 4, [1.0, 4.0, 2.0, 0.0], tolerance=0.01)
    assert len(polys) == 1 and abs(abs(signed_area(polys[0])) - math.pi * 4) < 0.1
    assert stroke_polygons([[5.0, 5.0]], [4.0], cap="butt") == []
    pts = [[0.0, 0], [0, 0], [10, 0], [10, 0], [10, 0], [20, 5]]
    check_polys(stroke_polygons(pts, np.full(6, 3.0)))


def test_zero_width_is_empty():
    assert stroke_polygons([[0.0, 0], [10, 0], [10, 10]], [0, 0, 0]) == []
    assert stroke_polygons(np.zeros((0, 2)), np.zeros(0)) == []


def test_zero_width_middle_segment():
    pts = np.array([[10.0, 50], [40, 50], [60, 50], [90, 50]])
    w = np.array([6.0, 0.0, 0.0, 6.0])
    polys = stroke_polygons(pts, w)
    check_polys(polys)
    img = rasterize(polys, (100, 100), 1)
    assert not img[:, 45:56].any()


def test_contained_disk_segment():
    polys = stroke_polygons([[50.0, 50], [51, 50]], [20.0, 2.0], tolerance=0.01)
    assert len(polys) == 1
    check_polys(polys)
    assert abs(abs(signed_area(polys[0])) - math.pi * 100) < 1.0


def test_bad_arguments():
    with pytest.raises(ValueError):
        stroke_polygons([[0.0, 0], [1, 1]], [1, 1], cap="triangle")
    with pytest.raises(ValueError):
        stroke_polygons([[0.0, 0], [1, 1]], [1, 1], tolerance=0)


# ---------------------------------------------------------------- property test

coord = st.floats(0, 100, allow_nan=False, allow_infinity=False)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    pts=st.lists(st.tuples(coord, coord), min_size=1, max_size=25),
    data=st.data(),
    closed=st.booleans(),
    cap=st.sampled_from(["round", "butt", "square"]),
)
def test_property_random_polylines(pts, data, closed, cap):
    n = len(pts)
    w = data.draw(st.lists(st.floats(0, 10), min_size=n, max_size=n))
    P = np.array(pts, dtype=np.float64)
    W = np.array(w, dtype=np.float64)
    polys = stroke_polygons(P, W, closed=closed, cap=cap)
    check_polys(polys)
    if polys:
        allp = np.vstack(polys)
        m = W.max() + 1e-9
        assert (allp >= P.min(axis=0) - m).all()
        assert (allp <= P.max(axis=0) + m).all()
        assert polygons_to_svg_path(polys).startswith("M ")


# ---------------------------------------------------------------- formatting

def test_fmt_num():
    assert fmt_num(-0.0001) == "0"
    assert fmt_num(-0.0) == "0"
    assert fmt_num(0.30000000000000004) == "0.3"
    assert fmt_num(2.0) == "2"
    assert fmt_num(-1.005, 3) == "-1.005"
    assert fmt_num(12.345678) == "12.35"
    assert fmt_num(100.0) == "100"


def test_svg_path():
    sq = np.array([[0.0, 0], [1, 0], [1, 1.5]])
    s = polygons_to_svg_path([sq, sq + 2], fmt_num)
    assert s == "M 0,0 L 1,0 L 1,1.5 Z M 2,2 L 3,2 L 3,3.5 Z"
    assert polygons_to_svg_path([]) == ""
    assert polygons_to_svg_path([sq], lambda v: f"{v:.1f}").startswith("M 0.0,0.0 L")


def test_svg_default_fast_path_matches_fmt_num():
    rng = np.random.default_rng(3)
    q = np.round(rng.uniform(-50, 50, size=(500, 2)), 3)
    q[:4] = [[-0.005, 0.005], [-0.0001, 0.30000000000000004], [2.0, -3.0], [1.125, 1e-9]]
    polys = [q[:250], q[250:]]
    slow = polygons_to_svg_path(polys, lambda v: fmt_num(v))
    assert polygons_to_svg_path(polys) == slow
    assert polygons_to_svg_path(polys, fmt_num) == slow
    assert "-0," not in slow and "-0 " not in slow
