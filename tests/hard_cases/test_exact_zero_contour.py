"""Vertices with d = n·(C − x) exactly 0, or within 1e-17 of 0: one closed contour loop, no NaN.

Orthographic cameras looking along the pole axis put the equator exactly on the contour plane.
"""

from __future__ import annotations

import numpy as np
import pytest

from ._util import assert_finite, mesh_of, octahedron, ortho_camera, render, uv_sphere

# (view direction, how many corner d values are exactly 0 / within 1e-16 but non-zero)
TILTS = [(0.0, 0.0), (0.0, 1e-17), (1e-17, 1e-17), (-1e-17, 3e-17)]


def _corner_d(pipe, cam):
    m = pipe.mesh
    return np.einsum("fkc,fkc->fk", pipe.corner_normals, cam.view_vectors(m.vertices[m.faces]))


@pytest.mark.parametrize("tilt", TILTS)
def test_octahedron_equator_on_contour_plane(tilt):
    """Smooth octahedron (no creases) seen along -z: its equator vertices have normals (±1,0,0),
    (0,±1,0), so d == 0 exactly (or ±1e-17 with the tilt). Expected: exactly one closed,
    visible contour loop lying on the equator square |x| + |y| = 1 (z within 1e-15), i.e. the
    image square |u-200| + |v-200| = 100 px, and no NaN."""
    cam = ortho_camera((tilt[0], tilt[1], -1.0))
    strokes, pipe = render(mesh_of(octahedron()), cam, crease_angle=179.0)
    d = _corner_d(pipe, cam)
    eq = np.abs(pipe.mesh.vertices[pipe.mesh.faces][..., 2]) == 0
    assert np.abs(d[eq]).max() <= 1e-16  # premise: the equator is on the contour plane
    if tilt == (0.0, 0.0):
        assert (d[eq] == 0).all()
    assert_finite(strokes)
    assert len(strokes) == 1, [(s.kind, s.qi, s.closed, len(s.xy)) for s in strokes]
    s = strokes[0]
    assert s.kind == "contour" and s.closed and s.qi == 0
    assert np.abs(s.xyz[:, 2]).max() <= 1e-15
    assert np.allclose(np.abs(s.xyz[:, 0]) + np.abs(s.xyz[:, 1]), 1.0, atol=1e-12)
    assert np.allclose(np.abs(s.xy[:, 0] - 200) + np.abs(s.xy[:, 1] - 200), 100.0, atol=1e-9)
    # the loop goes all the way round: it visits the four image quadrants' corners
    for corner in ((300, 200), (200, 100), (100, 200), (200, 300)):
        assert np.min(np.hypot(*(s.xy - corner).T)) < 50.0 + 1e-9
    assert abs(s.length() - 4 * np.hypot(100, 100)) < 1e-6


@pytest.mark.parametrize("tilt", TILTS)
def test_uv_sphere_equator_ring_on_contour_plane(tilt):
    """UV sphere whose equator ring has z == 0.0 exactly, seen along its pole axis: the equator
    corners' d are rounding noise of both signs (|d| < 1e-15). Expected: one closed visible
    contour loop on the equator (|z| < 1e-15), radius between the inscribed polygon's apothem
    100 cos(pi/32) px and 100 px."""
    cam = ortho_camera((tilt[0], tilt[1], -1.0))
    strokes, pipe = render(mesh_of(uv_sphere(16, 32)), cam)
    d = _corner_d(pipe, cam)
    eq = np.abs(pipe.mesh.vertices[pipe.mesh.faces][..., 2]) == 0
    assert np.abs(d[eq]).max() < 1e-15 and (np.abs(d[~eq]) > 0.1).all()  # premise
    assert_finite(strokes)
    assert len(strokes) == 1, [(s.kind, s.qi, s.closed, len(s.xy)) for s in strokes]
    s = strokes[0]
    assert s.kind == "contour" and s.closed and s.qi == 0
    assert np.abs(s.xyz[:, 2]).max() < 1e-15
    rad = np.hypot(*(s.xy - 200.0).T)
    assert rad.min() > 100 * np.cos(np.pi / 32) - 1e-9 and rad.max() < 100 + 1e-9
    assert abs(s.length() - 32 * 2 * 100 * np.sin(np.pi / 32)) < 1e-6  # the full 32-gon


def test_perturbed_vertices_1e17():
    """Equator vertices moved off the plane by ±1e-17 (below one ulp of 1.0 but not of 0.0):
    still one closed visible loop on the equator."""
    v, f = uv_sphere(16, 32)
    eq = v[:, 2] == 0
    rng = np.random.default_rng(3)
    v[eq, 2] = rng.choice([-1e-17, 1e-17], int(eq.sum()))
    strokes, _ = render(mesh_of((v, f)), ortho_camera((0, 0, -1.0)))
    assert_finite(strokes)
    assert len(strokes) == 1 and strokes[0].closed and strokes[0].qi == 0
    assert np.abs(strokes[0].xyz[:, 2]).max() < 1e-15
