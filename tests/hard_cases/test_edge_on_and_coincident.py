"""Edge-on faces and coincident image lines: no crash, no NaN, every image line drawn once."""

from __future__ import annotations

import numpy as np
import pytest

from nprcli.camera import Camera

from ._util import UP_Y, assert_finite, mesh_of, render, total_length

QUAD_Y0 = (np.array([[-1, 0, -1], [1, 0, -1], [1, 0, 1], [-1, 0, 1]], float), np.array([[0, 1, 2], [0, 2, 3]]))


def _covered_length(strokes, axis=0):
    """Length of the union of the strokes' images along one axis (all strokes on one line)."""
    iv = sorted((min(a, b), max(a, b)) for s in strokes for a, b in zip(s.xy[:-1, axis], s.xy[1:, axis]))
    total, end = 0.0, -np.inf
    for a, b in iv:
        if b > end:
            total += b - max(a, end)
            end = b
    return total


@pytest.mark.parametrize("types", [("boundary",), ("contour", "boundary", "crease", "silhouette")])
def test_flat_quad_exactly_edge_on_ortho(types):
    """Quad in the plane y=0 seen along -z (orthographic): its image is the segment v=200,
    u in [100, 300]. Expected: all strokes on that line, no NaN, visible ink exactly 200 px
    (the front edge; the back edge coincides and is hidden, the side edges have zero length)."""
    cam = Camera(np.array([0, 0, 5.0]), np.zeros(3), UP_Y, 400, 400, ortho=True, ortho_height=4.0)
    strokes, _ = render(mesh_of(QUAD_Y0), cam, types, silhouette=True)
    assert_finite(strokes)
    assert strokes
    for s in strokes:
        assert np.allclose(s.xy[:, 1], 200.0, atol=1e-9)
    vis = [s for s in strokes if s.qi == 0]
    assert abs(_covered_length(vis) - 200.0) < 1e-6
    assert abs(total_length(vis) - 200.0) < 1e-6, [(s.kind, s.qi, s.length()) for s in strokes]


def test_flat_quad_exactly_edge_on_perspective():
    """The same quad seen in perspective from (0, 0, 5): the front edge spans
    u = 200 ± f/4, the back edge u = 200 ± f/6 and the side edges run between them, folding back
    onto the front edge's image. Expected: visible ink covers the front edge once: total visible
    length == covered length == f/2 px (f = 200 / tan 20°)."""
    cam = Camera(np.array([0, 0, 5.0]), np.zeros(3), UP_Y, 400, 400, fov_deg=40.0)
    strokes, _ = render(mesh_of(QUAD_Y0), cam, ("boundary",))
    assert_finite(strokes)
    f = 200.0 / np.tan(np.radians(20.0))
    for s in strokes:
        assert np.allclose(s.xy[:, 1], 200.0, atol=1e-9)
    vis = [s for s in strokes if s.qi == 0]
    assert abs(_covered_length(vis) - f / 2) < 1e-6
    assert abs(total_length(vis) - f / 2) < 1e-6, (
        f"visible ink {total_length(vis):.2f} px for a {f / 2:.2f} px line: drawn more than once; "
        f"strokes {[(s.kind, s.qi, round(s.length(), 2), s.xy[:, 0].round(1).tolist()) for s in strokes]}")


def _projected_edge_length(cam, a, b):
    xy, _ = cam.project(np.array([a, b], float))
    return float(np.hypot(*(xy[1] - xy[0])))


@pytest.mark.parametrize("ortho", [True, False], ids=["ortho", "persp"])
def test_shared_edge_of_two_objects_drawn_once(ortho):
    """Two unit quads as two objects sharing the edge x=0 (same 3D line twice, equal depth).
    Expected: visible boundary ink == the projected lengths of the 7 distinct edges (the outer
    rectangle plus the shared edge once), and the shared edge's second copy is hidden."""
    q1 = (np.array([[-1, -1, 0], [0, -1, 0], [0, 1, 0], [-1, 1, 0]], float), np.array([[0, 1, 2], [0, 2, 3]]))
    q2 = (np.array([[0, -1, 0], [1, -1, 0], [1, 1, 0], [0, 1, 0]], float), np.array([[0, 1, 2], [0, 2, 3]]))
    cam = Camera(np.array([0.3, 0.2, 5.0]), np.zeros(3), UP_Y, 400, 400, fov_deg=40.0, ortho=ortho,
                 ortho_height=4.0)
    strokes, _ = render(mesh_of(q1, q2), cam, ("boundary",))
    assert_finite(strokes)
    edges = [((-1, -1, 0), (0, -1, 0)), ((0, -1, 0), (1, -1, 0)), ((1, -1, 0), (1, 1, 0)),
             ((1, 1, 0), (0, 1, 0)), ((0, 1, 0), (-1, 1, 0)), ((-1, 1, 0), (-1, -1, 0)), ((0, -1, 0), (0, 1, 0))]
    expect = sum(_projected_edge_length(cam, a, b) for a, b in edges)
    assert abs(total_length(strokes, lambda s: s.qi == 0) - expect) < 1e-6
    shared_len = _projected_edge_length(cam, (0, -1, 0), (0, 1, 0))
    assert abs(total_length(strokes, lambda s: s.qi > 0) - shared_len) < 1e-6


def test_two_coincident_spheres_ortho_view_drawn_once():
    """Two identical spheres, one exactly behind the other along an orthographic view:
    their contours coincide in the image. Expected: the front one fully visible (QI 0), the
    rear one fully hidden (QI > 0), no NaN."""
    from nprcli.mesh.shapes import icosphere

    front = icosphere(3, 1.0, (0, 0, 0))
    rear = icosphere(3, 1.0, (0, 0, -4.0))
    cam = Camera(np.array([0, 0, 10.0]), np.zeros(3), UP_Y, 400, 400, ortho=True, ortho_height=4.0)
    strokes, _ = render(mesh_of(front, rear), cam, ("contour",))
    assert_finite(strokes)
    f_len = total_length(strokes, lambda s: s.obj == 0)
    assert f_len > 500 and total_length(strokes, lambda s: s.obj == 0 and s.qi == 0) == f_len
    r_len = total_length(strokes, lambda s: s.obj == 1)
    assert r_len > 500
    assert total_length(strokes, lambda s: s.obj == 1 and s.qi == 0) < 0.01 * r_len
