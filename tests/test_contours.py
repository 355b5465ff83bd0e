"""Contour geometry against closed-form answers: spheres, cylinders, exact d == 0, cube edges."""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh

from nprcli.camera import Camera
from tests.support import icosphere, make_mesh, npr_json, render_strokes, trimesh_parts, write_obj

W = H = 1000
FOV = 30.0
EYE_DIST = 4.0
# unit sphere seen from distance 4: the tangent cone has half-angle asin(1/4)
R_PERSP = 0.5 * H * math.tan(math.asin(1.0 / EYE_DIST)) / math.tan(math.radians(FOV / 2))
TOL_PX = 0.2


def _persp_camera():
    return Camera(np.array([0.0, 0.0, EYE_DIST]), np.zeros(3), np.array([0.0, 1.0, 0.0]), W, H, FOV)


def _assert_on_circle(xy, centre, radius, tol=TOL_PX):
    xy = np.asarray(xy, np.float64)
    r = np.hypot(*(xy - centre).T)
    assert np.abs(r - radius).max() < tol, (r.min() - radius, r.max() - radius)
    mid = 0.5 * (xy[1:] + xy[:-1])
    rm = np.hypot(*(mid - centre).T)
    assert np.abs(rm - radius).max() < tol, (rm.min() - radius, rm.max() - radius)


@pytest.fixture(scope="module")
def sphere5_mesh():
    return make_mesh(icosphere(5))


def test_sphere_contour_perspective_in_process(sphere5_mesh):
    strokes, pipe = render_strokes(sphere5_mesh, _persp_camera(), ("contour",))
    assert len(strokes) == 1
    s = strokes[0]
    assert s.kind == "contour" and s.closed and s.qi == 0
    assert np.array_equal(s.xy[0], s.xy[-1])
    assert len(s.xy) > 100
    _assert_on_circle(s.xy, np.array([500.0, 500.0]), R_PERSP)
    # the 3D points lie on the unit sphere's tangent circle: |x| = 1 (up to chord sag), z = 1/4
    assert np.all(np.abs(np.linalg.norm(s.xyz, axis=1) - 1.0) < 5e-3)
    assert np.all(np.abs(s.xyz[:, 2] - 0.25) < 5e-3)
    assert np.all(np.isfinite(s.depth)) and np.all(s.depth > 0)
    counts = pipe.stats.as_dict()["counts"]
    assert counts["strokes"] == 1 and counts["strokes_hidden"] == 0


def test_sphere_contour_perspective_cli(sphere_obj, tmp_path):
    doc = npr_json(sphere_obj, "--eye", "0,0,4", "--target", "0,0,0", "--up", "0,1,0", "--fov", "30",
                   "--size", "1000x1000", "--lines", "contour", tmp_path=tmp_path)
    assert doc["width"] == 1000 and doc["height"] == 1000
    strokes = doc["strokes"]
    assert len(strokes) == 1, [(s["type"], s["qi"], len(s["points"])) for s in strokes]
    s = strokes[0]
    assert s["type"] == "contour" and s["closed"] is True and s["qi"] == 0
    assert s["points"][0] == s["points"][-1]
    assert len(s["depth"]) == len(s["points"]) == len(s["face"])
    _assert_on_circle(s["points"], np.array([500.0, 500.0]), R_PERSP)


@pytest.mark.parametrize("eye", [(0.0, 0.0, 5.0), (3.0, -2.0, 1.5)])
def test_sphere_contour_orthographic(sphere5_mesh, eye):
    ortho_h = 2.5
    eye = np.array(eye)
    up = np.array([0.0, 1.0, 0.0])
    cam = Camera(eye, np.zeros(3), up, W, H, FOV, ortho=True, ortho_height=ortho_h)
    strokes, _ = render_strokes(sphere5_mesh, cam, ("contour",))
    assert len(strokes) == 1 and strokes[0].closed and strokes[0].qi == 0
    radius = 1.0 * H / ortho_h  # the projected radius of the unit sphere
    _assert_on_circle(strokes[0].xy, np.array([500.0, 500.0]), radius)
    # orthographic contour is the great circle perpendicular to the view direction
    f = -eye / np.linalg.norm(eye)
    assert np.abs(strokes[0].xyz @ f).max() < 5e-3


def test_sphere_contour_orthographic_cli(sphere_obj, tmp_path):
    # --ortho with --eye fits the extent: half height = radius / (1 - 2*margin)
    doc = npr_json(sphere_obj, "--eye", "0,0,4", "--target", "0,0,0", "--ortho", "--size", "1000x1000",
                   "--margin", "0.1", "--lines", "contour", tmp_path=tmp_path)
    assert len(doc["strokes"]) == 1 and doc["strokes"][0]["closed"]
    radius = 500.0 * (1 - 2 * 0.1)
    # the fit uses the largest vertex extent, which is exactly 1 for an icosphere
    _assert_on_circle(doc["strokes"][0]["points"], np.array([500.0, 500.0]), radius)


@pytest.mark.parametrize("rho,sections", [(3.0, 256), (6.0, 256), (3.0, 1024)])
def test_cylinder_contour_azimuth(rho, sections):
    """Contour azimuth = arccos(r / rho). Tolerance: a quarter of the section angle. The vertex
    normals are area-weighted and trimesh splits each side quad into two triangles, so a rim
    vertex gets 2:1 weight from one neighbouring quad and its normal is rotated by step/6
    (0.23 degrees at 256 sections); the contour follows that rotation."""
    r = 1.0
    step = 360.0 / sections
    cyl = trimesh.creation.cylinder(radius=r, height=2.0, sections=sections)
    mesh = make_mesh(cyl)
    cam = Camera(np.array([rho, 0.0, 0.0]), np.zeros(3), np.array([0.0, 0.0, 1.0]), 800, 800, 60.0)
    strokes, _ = render_strokes(mesh, cam, ("contour",))
    contour = [s for s in strokes if s.kind == "contour"]
    assert contour, "no contour on the cylinder"
    xyz = np.concatenate([s.xyz for s in contour])
    az = np.degrees(np.arctan2(xyz[:, 1], xyz[:, 0]))
    expect = math.degrees(math.acos(r / rho))
    assert np.abs(np.abs(az) - expect).max() < 0.25 * step, (np.abs(az).min(), np.abs(az).max(), expect)
    # the two lines are mirror images of each other (the cylinder is symmetric about y = 0)
    assert np.abs(az).max() - np.abs(az).min() < 0.5 * step
    # both lines exist and each runs the full height of the side
    for sign in (1, -1):
        side = xyz[np.sign(az) == sign]
        assert len(side) > 0
        assert side[:, 2].min() < -0.99 and side[:, 2].max() > 0.99
    assert all(s.qi == 0 for s in contour)


# --- sign rule where d == 0 exactly -------------------------------------------------------

def _octahedron():
    v = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], np.float64)
    f = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4],
                  [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]], np.int64)
    return trimesh.Trimesh(v, f, process=False)


def _exact_zero_count(pipe, cam):
    from nprcli.lines import features as ft
    m = pipe.mesh
    d = ft._dot3(pipe.corner_normals, cam.view_vectors(m.vertices[m.faces]))
    return int((d == 0).sum())


@pytest.mark.parametrize("eye,up", [((0, 0, 5), (0, 1, 0)), ((5, 0, 0), (0, 1, 0)), ((0, 5, 0), (0, 0, 1))])
@pytest.mark.parametrize("sub", [1, 3])
def test_d_zero_icosphere_axis_orthographic(eye, up, sub):
    from nprcli.pipeline import Features, Pipeline

    mesh = make_mesh(icosphere(sub))
    cam = Camera(np.array(eye, float), np.zeros(3), np.array(up, float), 500, 500, 30, ortho=True,
                 ortho_height=3.0)
    pipe = Pipeline(mesh, cam, Features(types=("contour",)))
    assert _exact_zero_count(pipe, cam) > 0, "test premise: some corners have d == 0 exactly"
    strokes = pipe.strokes
    assert len(strokes) == 1, [(s.kind, s.closed, len(s.xy)) for s in strokes]
    assert strokes[0].closed and strokes[0].qi == 0
    assert np.isfinite(strokes[0].xy).all()


def test_d_zero_octahedron_one_loop():
    from nprcli.pipeline import Features, Pipeline

    mesh = make_mesh(_octahedron())
    cam = Camera(np.array([0.0, 0.0, 5.0]), np.zeros(3), np.array([0.0, 1.0, 0.0]), 500, 500, 30,
                 ortho=True, ortho_height=3.0)
    # crease angle above the octahedron's 70.5 degree normal jump: smooth normals everywhere
    pipe = Pipeline(mesh, cam, Features(types=("contour",), crease_angle=80.0))
    assert _exact_zero_count(pipe, cam) > 0
    strokes = pipe.strokes
    assert len(strokes) == 1 and strokes[0].closed
    # the loop runs through the four equator vertices (where d == 0)
    pts = np.unique(np.round(strokes[0].xyz, 9), axis=0)
    assert np.all(np.abs(pts[:, 2]) < 1e-9)
    assert len(pts) == 4


def test_d_zero_cli_ortho_along_axis(tmp_path):
    path = write_obj(tmp_path / "ico.obj", trimesh_parts(icosphere(3)))
    doc = npr_json(path, "--eye", "0,0,5", "--target", "0,0,0", "--ortho", "--size", "500x500",
                   "--lines", "contour", tmp_path=tmp_path)
    assert len(doc["strokes"]) == 1 and doc["strokes"][0]["closed"]


# --- every edge drawn once -----------------------------------------------------------------

def _segments_2d(strokes, digits=6):
    segs = []
    for s in strokes:
        p = np.round(s.xy, digits)
        for a, b in zip(p[:-1], p[1:]):
            if np.array_equal(a, b):
                continue
            segs.append(tuple(sorted((tuple(a), tuple(b)))))
    return segs


def _length_3d(strokes):
    return sum(float(np.linalg.norm(np.diff(s.xyz, axis=0), axis=1).sum()) for s in strokes)


def _box_camera():
    return Camera(np.array([2.5, 1.7, 3.1]), np.zeros(3), np.array([0.0, 1.0, 0.0]), 600, 600, 30.0)


def test_subdivided_cube_every_edge_once():
    box = trimesh.creation.box()
    v, f = box.vertices, box.faces
    for _ in range(2):  # each cube edge becomes 4 mesh edges
        v, f = trimesh.remesh.subdivide(v, f)
    mesh = make_mesh(trimesh.Trimesh(v, f, process=False))
    strokes, _ = render_strokes(mesh, _box_camera(), ("silhouette", "crease", "boundary"))
    segs = _segments_2d(strokes)
    assert len(segs) == len(set(segs)), "a 2D segment is drawn by two strokes"
    # the twelve unit edges, each exactly once (visible and hidden strokes together)
    assert _length_3d(strokes) == pytest.approx(12.0, abs=1e-6)
    assert {s.kind for s in strokes} <= {"silhouette", "crease"}
    assert sum(1 for s in strokes if s.qi > 0) > 0  # three edges are behind the cube


def test_cube_every_edge_once():
    """A plain 12-triangle cube: its 12 edges are 90-degree creases and must each be drawn once."""
    mesh = make_mesh(trimesh.creation.box())
    strokes, _ = render_strokes(mesh, _box_camera(), ("silhouette", "crease", "boundary"))
    segs = _segments_2d(strokes)
    assert len(segs) == len(set(segs)), "a 2D segment is drawn by two strokes"
    assert _length_3d(strokes) == pytest.approx(12.0, abs=1e-6)
