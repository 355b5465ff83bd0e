"""Cusps: a torus at 20-30 degrees elevation, contour visibility against the analytic torus.

Reference: each sample of a contour stroke is moved onto the analytic torus (radially in its
tube section), and called hidden iff the segment eye -> point enters the solid torus
((sqrt(x²+y²) − R)² + z² − r² < 0) strictly before it (the last 1e-3 of the segment is left out:
the line of sight grazes the surface at a contour point). The reference converges with mesh
resolution (mislabelled share near cusps 2.2% / 0.5% / 0.16% at 160x80 / 240x120 / 320x160 at
20°), so the test uses 240x120.
"""

from __future__ import annotations

import numpy as np
import pytest

from nprcli.camera import Camera
from nprcli.mesh.shapes import torus

from ._util import UP_Z, assert_finite, mesh_of, render, resample, torus_hidden

R, r = 1.0, 0.4
NEAR_PX = 25.0


@pytest.fixture(scope="module")
def torus_mesh():
    return mesh_of(torus(R, r, 240, 120))


@pytest.mark.parametrize("elevation", [20.0, 30.0])
def test_torus_cusps_match_analytic(torus_mesh, elevation):
    """Expected: the inner contour has cusps (>= 4 open strokes, some hidden contour), and the
    mislabelled length is < 2% both of the contour within 25 px of the visibility changes (the
    cusp neighbourhoods) and of the whole contour; QI never negative, all finite."""
    e = np.radians(elevation)
    cam = Camera(4.0 * np.array([np.cos(e), 0.0, np.sin(e)]), np.zeros(3), UP_Z, 800, 800, fov_deg=45.0)
    strokes, _ = render(torus_mesh, cam, ("contour",))
    assert_finite(strokes)
    assert all(s.qi >= 0 for s in strokes)
    opened = [s for s in strokes if not s.closed]
    assert len(opened) >= 4
    pts, w, hid = [], [], []
    for s in strokes:
        q, ww = resample(s, 0.25)
        pts.append(q), w.append(ww), hid.append(np.full(len(ww), s.qi > 0))
    pts, w, hid = np.concatenate(pts), np.concatenate(w), np.concatenate(hid)
    xy, _ = cam.project(pts)
    ends = np.array([s.xy[i] for s in opened for i in (0, -1)])
    near = np.min(np.linalg.norm(xy[:, None] - ends[None], axis=2), axis=1) < NEAR_PX
    ref = torus_hidden(cam, pts, R, r)
    assert ref.any() and (ref & near).any()  # premise: hidden contour at the cusps
    bad = ref != hid
    near_share = w[bad & near].sum() / w[near].sum()
    all_share = w[bad].sum() / w.sum()
    assert near_share < 0.02, (near_share, w[near].sum())
    assert all_share < 0.02, all_share
    # visible pieces near the cusps exist and are mostly right
    assert w[near & ~hid].sum() > 20.0
