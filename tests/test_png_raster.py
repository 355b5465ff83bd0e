"""PNG rasterization: exact area coverage (nprcli.output.raster), compositing like SVG viewers
(nprcli.output.png), the batched outlines it fills (outline.stroke_outlines), and agreement
with cairosvg rendering the SVG of the same drawing.

Agreement is measured on the line pixels (ink in either image) as |grey difference| in levels
of 255. Our coverage is exact; cairo samples 15 sub-rows per pixel, so single pixels differ by
up to ~10 levels on slanted edges (cairo against its own rendering at 4x differs as much): the
99th percentile allows for that, the mean is held to 1.5 levels."""

from __future__ import annotations

import io

import numpy as np
import pytest
from PIL import Image

from nprcli.marks.outline import stroke_outlines, stroke_polygons
from nprcli.output.png import rasterize
from nprcli.output.raster import capsule_polygons, coverage
from nprcli.style.shading import Layer, Mark
from tests.support import REPO


def _dense(polys, groups, width, height, band_rows=256):
    xy = np.vstack(polys)
    counts = np.array([len(p) for p in polys])
    out = np.zeros((max(groups) + 1, height * width))
    for pix, g, v in coverage(xy, counts, np.array(groups), width, height, band_rows):
        assert np.all(np.diff(pix * (max(groups) + 1) + g) > 0)  # sorted, each (pixel, group) once
        assert np.all((v > 0) & (v <= 1))
        out[g, pix] = v
    return out.reshape(-1, height, width)


def _nonzero_reference(polys, width, height, s=64):
    """Share of s x s sample points per pixel with a nonzero winding number of all polygons."""
    ys, xs = np.mgrid[0:height * s, 0:width * s]
    px, py = (xs + 0.5) / s, (ys + 0.5) / s
    wind = np.zeros(px.shape)
    for poly in polys:
        for (ax, ay), (bx, by) in zip(poly, np.roll(poly, -1, axis=0)):
            if ay == by:
                continue
            xc = ax + (py - ay) * (bx - ax) / (by - ay)
            wind += np.where((ay <= py) & (by > py) & (xc < px), 1, 0)
            wind -= np.where((by <= py) & (ay > py) & (xc < px), 1, 0)
    return (wind != 0).reshape(height, s, width, s).mean(axis=(1, 3))


def _star(c, r_out, r_in, n, turn=1.0):
    t = np.arange(2 * n) * np.pi / n * turn
    r = np.where(np.arange(2 * n) % 2 == 0, r_out, r_in)
    return np.column_stack([c[0] + r * np.cos(t), c[1] + r * np.sin(t)])


def test_rectangle_coverage_is_its_area_per_pixel():
    sq = np.array([[10.25, 5.5], [20.75, 5.5], [20.75, 8.5], [10.25, 8.5]])
    d = _dense([sq], [0], 32, 16)[0]
    assert d.sum() == pytest.approx(10.5 * 3)
    assert d[5, 10] == pytest.approx(0.75 * 0.5) and d[6, 15] == 1.0 and d[8, 20] == pytest.approx(0.375)
    assert d[5, 15] == pytest.approx(0.5)  # a span pixel of a row the rectangle starts in


@pytest.mark.parametrize("seed", range(4))
def test_random_polygons_match_a_fine_sampling(seed):
    """Triangles and non-convex stars, partly outside the image: per pixel within the error
    of the 64 x 64 sample reference."""
    rng = np.random.default_rng(seed)
    polys = [rng.uniform(-4, 24, (3, 2)), _star(rng.uniform(2, 18, 2), rng.uniform(3, 9), rng.uniform(1, 3), 5)]
    for k, poly in enumerate(polys):
        d = _dense([poly], [0], 20, 20, band_rows=3)[0]
        ref = _nonzero_reference([poly], 20, 20, s=40)
        assert np.abs(d - ref).max() < 0.03, (seed, k)


def test_polygons_of_one_group_unite_by_the_nonzero_rule():
    """Overlapping discs of one group (as the runs of a stroke overlap at joints): their union,
    pixel by pixel, not their sum nor their largest; another group is separate."""
    t = np.linspace(0, 2 * np.pi, 240, endpoint=False)[::-1]
    circles = (((8.3, 9.1), 4.2), ((11.6, 10.2), 3.1), ((9.7, 13.4), 2.6), ((14.3, 9.1), 4.2))
    discs = [np.column_stack([cx + r * np.cos(t), cy + r * np.sin(t)]) for (cx, cy), r in circles]
    d = _dense(discs, [0, 0, 0, 1], 24, 20)
    s = 64
    ys, xs = np.mgrid[0:20 * s, 0:24 * s]
    px, py = (xs + 0.5) / s, (ys + 0.5) / s
    inside = [np.hypot(px - cx, py - cy) < r for (cx, cy), r in circles]
    union = (inside[0] | inside[1] | inside[2]).reshape(20, s, 24, s).mean(axis=(1, 3))
    assert np.abs(d[0] - union).max() < 0.04  # sub-row sampling where two outlines cross in a pixel
    assert abs(d[0].sum() - union.sum()) < 0.05
    assert np.abs(d[1] - inside[3].reshape(20, s, 24, s).mean(axis=(1, 3))).max() < 0.02


def test_bands_do_not_change_pixels():
    rng = np.random.default_rng(5)
    polys = [_star(rng.uniform(5, 35, 2), rng.uniform(4, 12), rng.uniform(1, 4), 7) for _ in range(6)]
    groups = [0, 0, 1, 1, 2, 3]
    a = _dense(polys, groups, 40, 40, band_rows=256)
    for rows in (1, 5, 16):
        np.testing.assert_allclose(_dense(polys, groups, 40, 40, band_rows=rows), a, atol=1e-12)


def test_far_outside_coordinates_are_clipped_not_walked():
    """A polygon reaching a million pixels out costs its visible part only and is exact there."""
    big = np.array([[-1e6, -1e6], [1e6, -1e6 + 1], [30.5, 12.5]])
    d = _dense([big], [0], 40, 30)[0]
    ref = _nonzero_reference([big], 40, 30, s=16)
    assert np.abs(d - ref).max() < 0.07
    assert _dense([np.array([[50.0, 5], [60, 5], [55, 9]]) - [100, 0]], [0], 40, 30).sum() == 0


def test_capsules_have_the_area_of_a_capsule():
    p0 = np.array([[5.0, 5.0], [20.0, 20.0], [30.2, 8.7]])
    p1 = np.array([[15.0, 5.0], [20.0, 20.0], [34.0, 12.1]])
    r = np.array([2.0, 1.5, 0.6])
    xy, starts, counts = capsule_polygons(p0, p1, r, tolerance=0.001)
    d = _dense([xy[s:s + n] for s, n in zip(starts, counts)], [0, 1, 2], 40, 30)
    length = np.hypot(*(p1 - p0).T)
    np.testing.assert_allclose(d.sum(axis=(1, 2)), 2 * r * length + np.pi * r ** 2, rtol=1e-3)


def test_stroke_outlines_are_stroke_polygons_in_one_pass():
    rng = np.random.default_rng(0)
    strokes = []
    for _ in range(400):
        n = int(rng.integers(1, 20))
        t = np.cumsum(rng.normal(0, 0.6, n))
        xy = np.cumsum(np.column_stack([np.cos(t), np.sin(t)]) * rng.uniform(0.05, 3), axis=0)
        if rng.random() < 0.2:
            xy = np.repeat(xy, 2, axis=0)[:n]  # repeated points
        if rng.random() < 0.05:
            xy[0] = np.nan
        w = rng.uniform(0, 6, len(xy)) if rng.random() < 0.6 else np.full(len(xy), rng.uniform(0, 4))
        closed = bool(rng.random() < 0.3)
        if closed and len(xy) > 2 and rng.random() < 0.5:
            xy[-1] = xy[0]
        strokes.append((xy, w, closed, ["round", "butt", "square"][int(rng.integers(0, 3))]))
    xy, starts, counts, owner = stroke_outlines(strokes, tolerance=0.05)
    got = [[] for _ in strokes]
    for s, c, o in zip(starts, counts, owner):
        got[o].append(xy[s:s + c])
    for k, stroke in enumerate(strokes):
        ref = stroke_polygons(*stroke, tolerance=0.05)
        assert len(ref) == len(got[k]), k
        for a, b in zip(ref, got[k]):
            np.testing.assert_allclose(b, a, atol=1e-9)


def _mark(xy, width, color=(0.0, 0.0, 0.0), alpha=1.0, closed=False, cap="round"):
    xy = np.asarray(xy, np.float64)
    return Mark(xy, np.full(len(xy), float(width)), color, alpha, closed, cap, "contour", 0)


def _px(img, y, x):
    return tuple(int(v) for v in img[y, x])


def test_marks_composite_one_over_the_other_as_svg_elements():
    """Each mark is its own element: translucent marks build up where they overlap, a later
    mark covers an earlier one, within a layer as across layers."""
    a = _mark([[10, 20], [50, 20]], 10, alpha=0.5, cap="butt")
    b = _mark([[30, 10], [30, 30]], 10, alpha=0.5, cap="butt")
    red = _mark([[10, 40], [50, 40]], 6, color=(1.0, 0.0, 0.0), cap="butt")
    blue = _mark([[30, 34], [30, 46]], 6, color=(0.0, 0.0, 1.0), cap="butt")
    img = np.asarray(rasterize([Layer(1, "a", [a, b, red]), Layer(2, "b", [blue])], 60, 60, "#ffffff"))
    np.testing.assert_allclose(img[20, 15, :3], 127.5, atol=0.6)  # one at 50 %
    np.testing.assert_allclose(img[20, 30, :3], 63.75, atol=0.6)  # two: 1 - 0.5 * 0.5 of black
    assert _px(img, 40, 15) == (255, 0, 0, 255) and _px(img, 40, 30) == (0, 0, 255, 255)


def test_transparent_background_gives_straight_alpha():
    half = _mark([[5, 10], [35, 10]], 3, color=(0.2, 0.4, 0.6), alpha=0.5, cap="butt")  # rows 8.5 to 11.5
    img = np.asarray(rasterize([Layer(1, "t", [half])], 40, 20, None))
    assert _px(img, 10, 20)[:3] == (51, 102, 153) and abs(_px(img, 10, 20)[3] - 127.5) < 0.6
    assert _px(img, 11, 20)[:3] == (51, 102, 153) and abs(_px(img, 11, 20)[3] - 63.75) < 0.6  # half a row
    assert img[0, 0, 3] == 0 and img[..., 3].max() == 128


def test_underlay_under_the_marks():
    under = np.zeros((20, 40, 4))
    under[:, :20] = (0.0, 1.0, 0.0, 1.0)
    under[:, 20:] = (0.0, 0.0, 1.0, 0.5)
    mark = _mark([[0, 10], [40, 10]], 3, cap="butt")  # rows 8.5 to 11.5
    img = np.asarray(rasterize([Layer(1, "t", [mark])], 40, 20, "#ffffff", underlay=under))
    assert _px(img, 2, 5) == (0, 255, 0, 255)
    np.testing.assert_allclose(img[2, 30], (127.5, 127.5, 255, 255), atol=0.6)
    assert _px(img, 10, 5) == (0, 0, 0, 255) and _px(img, 10, 30) == (0, 0, 0, 255)
    np.testing.assert_allclose(img[11, 30], (63.75, 63.75, 127.5, 255), atol=0.6)  # half black over light blue


def _grey(img) -> np.ndarray:
    rgba = np.asarray(img.convert("RGBA"), np.float64)
    a = rgba[..., 3:4] / 255.0
    return (rgba[..., :3] * a + 255.0 * (1 - a)) @ np.array([0.299, 0.587, 0.114])


@pytest.mark.parametrize("style", ["default", "pencil", "ink", "technical", "plotter", "stipple", "hatch", "sketchy"])
def test_png_agrees_with_cairosvg(style):
    import cairosvg

    import nprcli
    size = (480, 400)
    drawing = nprcli.render(REPO / "samples" / "spot.obj", style=style, size=size, view=(120, 15))
    ours = _grey(drawing.image())
    ref = _grey(Image.open(io.BytesIO(cairosvg.svg2png(bytestring=drawing.to_svg(), output_width=size[0],
                                                       output_height=size[1]))))
    line = (ours < 254.5) | (ref < 254.5)
    assert line.sum() > 1000
    diff = np.abs(ours - ref)[line]
    assert diff.mean() < 1.5, (style, diff.mean())
    assert np.percentile(diff, 99) <= 14, (style, np.percentile(diff, 99))
    ink, ink_ref = (255 - ours).sum(), (255 - ref).sum()
    assert abs(ink / ink_ref - 1) < 0.01, (style, ink / ink_ref)
