"""Rays aimed exactly at mesh edges, face diagonals and vertices: every surface counts once.

A ray that enters a closed box through an edge (or vertex) and leaves through another edge,
vertex or the interior of a face crosses the box's surface exactly twice: QI 2, never 1, 3 or 4.
"""

from __future__ import annotations

import numpy as np
import pytest

from nprcli.camera import Camera
from nprcli.visibility.raycast import RayCaster

from ._util import UP_Y, UP_Z, box, mesh_of, render

ISO = np.array([-1.0, -1.0, -1.0]) / np.sqrt(3.0)

# points on the box [-1,1]^3 the ray passes through before reaching the probe behind it
ON_BOX = {
    "front vertex": (1, 1, 1),             # leaves through the opposite vertex (-1,-1,-1)
    "middle of front edge x=y=1": (1, 1, 0),
    "middle of front edge x=z=1": (1, 0, 1),
    "face diagonal of x=1": (1, 0.5, 0.5),
    "face interior x=1": (1, -0.5, 0.5),
    "on the x=1 diagonal near the edge": (1, 0.999, 0.999),
}


@pytest.fixture(scope="module")
def caster():
    return RayCaster(mesh_of(box()))


@pytest.mark.parametrize("ortho", [True, False], ids=["ortho", "persp"])
@pytest.mark.parametrize("name", list(ON_BOX))
def test_point_behind_box_feature_has_qi_2(caster, name, ortho):
    """Isometric view: the probe lies 3 box-diagonals behind the given box point on the same
    line of sight. Expected QI exactly 2 (in and out of the box)."""
    eye = -10.0 * ISO
    if ortho:
        cam = Camera(eye, np.zeros(3), UP_Z, 400, 400, ortho=True, ortho_height=5.0)
        probe = np.asarray(ON_BOX[name], float) + 6.0 * ISO
    else:
        cam = Camera(eye, np.zeros(3), UP_Z, 400, 400, fov_deg=30.0)
        q = np.asarray(ON_BOX[name], float)
        probe = eye + 2.0 * (q - eye)
    qi = caster.count_occluders(probe[None], np.full((1, 3), -1), cam)
    assert qi.tolist() == [2], (name, qi)


@pytest.mark.parametrize("ortho", [True, False], ids=["ortho", "persp"])
def test_axis_view_through_box_diagonals_and_edges(caster, ortho):
    """View along -z: rays through the centre (both side diagonals), through the middle of the
    front/back diagonal-free interior, and just inside the x=1 side. All QI 2."""
    if ortho:
        cam = Camera(np.array([0, 0, 10.0]), np.zeros(3), UP_Y, 400, 400, ortho=True, ortho_height=5.0)
        pts = np.array([[0, 0, -3], [0.5, 0.5, -3], [0.5, -0.5, -3], [-0.5, 0.5, -3], [0.99, 0.0, -3]])
    else:
        cam = Camera(np.array([0, 0, 10.0]), np.zeros(3), UP_Y, 400, 400, fov_deg=30.0)
        # points whose line of sight hits (x, y, 1) on the front face
        front = np.array([[0, 0], [0.5, 0.5], [0.5, -0.5], [-0.5, 0.5], [0.99, 0.0]])
        pts = np.c_[front * 13.0 / 9.0, np.full(len(front), -3.0)]
    qi = caster.count_occluders(pts, np.full((len(pts), 3), -1), cam)
    assert qi.tolist() == [2] * len(pts)


def _diamond_box_and_plane():
    """A 2x2x2 box turned 45 degrees about y, so its front and back edges lie in the plane x=0,
    and behind it a quad whose left boundary edge is the line x=0, z=-4, y in [-3, 3]."""
    v, f = box()
    c, s = np.cos(np.pi / 4), np.sin(np.pi / 4)
    rot = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    quad = (np.array([[0, -3, -4], [2, -3, -4], [2, 3, -4], [0, 3, -4]], float),
            np.array([[0, 1, 2], [0, 2, 3]]))
    return mesh_of((v @ rot.T, f), quad, names=["box", "plane"])


def _diamond_camera(ortho):
    a = np.radians(20.0)
    fwd = np.array([0.0, -np.sin(a), -np.cos(a)])  # in the plane x = 0
    return Camera(-10.0 * fwd, np.zeros(3), UP_Y, 400, 400, fov_deg=40.0, ortho=ortho, ortho_height=8.0), a


def _left_edge_qi(strokes):
    """(y, qi) samples of the plane's x=0 boundary edge, from its strokes."""
    out = []
    for s in strokes:
        if s.obj != 1 or s.kind != "boundary":
            continue
        on = np.abs(s.xyz[:, 0]) < 1e-9
        for k in range(len(s.xyz) - 1):
            if on[k] and on[k + 1]:
                ys = np.linspace(s.xyz[k, 1], s.xyz[k + 1, 1], 9)[1:-1]
                out += [(y, s.qi) for y in ys]
    return np.array(out)


@pytest.mark.parametrize("types", [("boundary",), ("boundary", "crease"), ("boundary", "crease", "silhouette")],
                         ids=["boundary", "boundary+crease", "boundary+crease+silhouette"])
@pytest.mark.parametrize("ortho", [True, False], ids=["ortho", "persp"])
def test_boundary_behind_box_edge_qi_2(types, ortho):
    """Every line of sight to the plane's left edge runs inside the plane x=0, so it enters the
    box exactly through its front edge and leaves exactly through its back edge (for the part
    of the edge behind the box). Expected: that part has QI 2, the rest QI 0, whatever other
    line types are drawn (the box's front edge is a crease; drawing it must not change the
    count of surfaces in front of the plane)."""
    strokes, _ = render(_diamond_box_and_plane(), _diamond_camera(ortho)[0], types)
    cam, a = _diamond_camera(ortho)
    samples = _left_edge_qi(strokes)
    assert len(samples) > 10
    # analytic: the ray from (0, y, -4) back toward the eye is inside the box where |z| <= sqrt2
    # (the box's x=0 section) and |y'| <= 1
    behind = []
    for y, _ in samples:
        p = np.array([0.0, y, -4.0])
        dirn = cam.eye - p if not ortho else -cam.forward
        t = np.linspace(0, 1, 4001)[:, None] * (np.linalg.norm(cam.eye - p) if not ortho else 20.0)
        q = p + t * dirn / np.linalg.norm(dirn)
        behind.append(bool(((np.abs(q[:, 2]) < np.sqrt(2) - 1e-9) & (np.abs(q[:, 1]) < 1 - 1e-9)).any()))
    behind = np.array(behind)
    assert 0.2 < behind.mean() < 0.8  # premise: part of the edge is behind the box
    qi = samples[:, 1].astype(int)
    # the transitions are exact split points (T-junctions with the box outline): no tolerance
    assert set(qi[behind].tolist()) == {2}, f"QI behind the box edge: {sorted(set(qi[behind].tolist()))}"
    assert set(qi[~behind].tolist()) == {0}, sorted(set(qi[~behind].tolist()))
