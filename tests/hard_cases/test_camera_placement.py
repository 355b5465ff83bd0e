"""Camera inside a closed mesh, and geometry crossing the near plane / leaving the frustum."""

from __future__ import annotations

import numpy as np
import pytest

from nprcli.camera import Camera
from nprcli.mesh.shapes import icosphere

from ._util import UP_Y, assert_finite, box, mesh_of, render, total_length

W = H = 1000


def test_eye_at_centre_of_sphere():
    """Eye at the centre of a closed sphere (radius 2): every vertex has d = n·(C − x) = −2 < 0,
    so there is no contour of it. A small sphere inside (at (0.4, 0.3, −1.2), off to one side) is
    fully visible (QI 0); one outside (at z = −5, its image clear of the inner one's) is behind
    the big sphere's wall: fully hidden with QI exactly 1."""
    big = icosphere(4, 2.0)
    inside = icosphere(3, 0.3, (0.4, 0.3, -1.2))
    outside = icosphere(3, 0.5, (-0.5, 0.0, -5.0))
    cam = Camera(np.zeros(3), np.array([0.0, 0.0, -1.0]), UP_Y, W, H, fov_deg=60.0)
    strokes, _ = render(mesh_of(big, inside, outside), cam, ("contour",))
    assert_finite(strokes)
    assert not [s for s in strokes if s.obj == 0]
    ins = [s for s in strokes if s.obj == 1]
    outs = [s for s in strokes if s.obj == 2]
    assert len(ins) == 1 and ins[0].closed and ins[0].qi == 0
    assert outs and {s.qi for s in outs} == {1}
    assert total_length(outs) > 100


def test_eye_inside_box_edges_cross_near_plane():
    """Eye at the origin inside the box [-1,1]^2 x [-3,1], looking down -z with fov 60: the back
    wall's square (depth 3) is drawn at half-size f/3 px about the centre; the four long edges
    run from its corners through the near plane and are clipped to the guard band (2x the
    image, about its centre). Expected: all strokes visible (QI 0; nothing lies between the eye
    and the walls it sees from inside), every point finite and inside [-W/2, 3W/2]^2, the back
    square present with side 2f/3 px."""
    cam = Camera(np.zeros(3), np.array([0.0, 0.0, -1.0]), UP_Y, W, H, fov_deg=60.0)
    strokes, _ = render(mesh_of(box((-1, -1, -3), (1, 1, 1))), cam, ("crease", "contour", "boundary", "silhouette"))
    assert_finite(strokes)
    assert strokes and all(s.qi == 0 for s in strokes)
    pts = np.concatenate([s.xy for s in strokes])
    assert (pts >= -W / 2 - 1e-6).all() and (pts <= 1.5 * W + 1e-6).all()
    f = 0.5 * H / np.tan(np.radians(30.0))
    half = f / 3.0
    corners = 500.0 + half * np.array([[1, 1], [1, -1], [-1, 1], [-1, -1]])
    for c in corners:
        assert np.min(np.linalg.norm(pts - c, axis=1)) < 1e-6
    # the long edges reach the guard band
    assert np.abs(pts - 500.0).max() > 999.0


@pytest.mark.parametrize("dist,expect", [(1.05, "circle"), (1.002, "none")])
def test_eye_just_outside_unit_sphere(dist, expect):
    """Eye just outside the unit sphere, fov 120 (f = 500 / tan 60 px): the contour is the circle
    of radius f · tan(asin(1/dist)) px: 898 px at 1.05 (inside the guard band, outside the
    image), 13600 px at 1.002 (wholly outside the guard band [-500, 1500]^2: clipped away).
    Expected: the circle (one closed visible loop, radius within 3 px: at this grazing angle one
    1e-4 of chord sag moves the image ~1 px) or no contour at all,
    never a NaN or a point outside the guard band."""
    mesh = mesh_of(icosphere(5))
    cam = Camera(np.array([0.0, 0.0, dist]), np.zeros(3), UP_Y, W, H, fov_deg=120.0)
    strokes, _ = render(mesh, cam, ("contour",))
    assert_finite(strokes)
    f = 500.0 / np.tan(np.radians(60.0))
    radius = f * np.tan(np.arcsin(1.0 / dist))
    if expect == "none":
        assert strokes == []
        return
    assert len(strokes) == 1 and strokes[0].closed and strokes[0].qi == 0
    rr = np.hypot(*(strokes[0].xy - 500.0).T)
    assert np.abs(rr - radius).max() < 3.0, (rr.min(), rr.max(), radius)


def test_contour_circle_cut_by_guard_band():
    """Eye at distance d from the unit sphere chosen so that the contour circle's image radius is
    1200 px: between the guard square's half-side (1000) and half-diagonal (1414). Expected: four
    open arcs in the guard square's corners, every point on the circle (±1 px) and inside
    [-500, 1500]^2. (One arc per corner: the closed chain's start point is not a break.)"""
    f = 500.0 / np.tan(np.radians(60.0))
    half_angle = np.arctan(1200.0 / f)
    dist = 1.0 / np.sin(half_angle)
    cam = Camera(np.array([0.0, 0.0, dist]), np.zeros(3), UP_Y, W, H, fov_deg=120.0)
    # the eye is 0.03 from the surface: the coarse mesh's contour is magnified ~40x, so refine
    # as the renderer does by default
    strokes, _ = render(mesh_of(icosphere(5)), cam, ("contour",), refine_tolerance=0.25)
    assert_finite(strokes)
    pts = np.concatenate([s.xy for s in strokes])
    assert (pts >= -500 - 1e-6).all() and (pts <= 1500 + 1e-6).all()
    assert not any(s.closed for s in strokes)
    assert len(strokes) == 4, [(s.xy[0].round(2).tolist(), s.xy[-1].round(2).tolist()) for s in strokes]
    assert (pts >= -500 - 1e-6).all() and (pts <= 1500 + 1e-6).all()
    assert np.abs(np.hypot(*(pts - 500.0).T) - 1200.0).max() < 1.0
    quadrants = {(bool(s.xy[:, 0].mean() > 500), bool(s.xy[:, 1].mean() > 500)) for s in strokes}
    assert len(quadrants) == 4
