"""Visibility (QI from Embree rays) against analytic occlusion: spheres, boxes, tori."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
import trimesh

from nprcli.camera import Camera, orbit_camera
from tests.support import icosphere, make_mesh, npr, npr_json, render_strokes, stroke_length, trimesh_parts, write_obj

# ---------------------------------------------------------------- analytic helpers

def _rays(cam: Camera, p: np.ndarray):
    """Rays (origin, unit dir, distance to p) from the eye / the ortho image plane to points p."""
    if cam.ortho:
        d = np.broadcast_to(cam.forward, p.shape)
        back = 100.0
        return p - back * d, d, np.full(len(p), back)
    v = p - cam.eye
    dist = np.linalg.norm(v, axis=1)
    return np.broadcast_to(cam.eye, p.shape), v / dist[:, None], dist


def hidden_by_sphere(cam, p, centre, radius):
    """(N,) True where the segment eye -> p enters the solid ball (p inside it or behind it)."""
    o, d, tp = _rays(cam, p)
    oc = o - np.asarray(centre)
    b = np.einsum("ij,ij->i", oc, d)
    c = np.einsum("ij,ij->i", oc, oc) - radius ** 2
    disc = b * b - c
    sq = np.sqrt(np.maximum(disc, 0))
    t1, t2 = -b - sq, -b + sq
    return (disc > 0) & (t1 < tp) & (t2 > 0)


def hidden_by_box(cam, p, lo, hi):
    o, d, tp = _rays(cam, p)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / d
        ta = (np.asarray(lo) - o) * inv
        tb = (np.asarray(hi) - o) * inv
    tmin = np.nanmax(np.minimum(ta, tb), axis=1)
    tmax = np.nanmin(np.maximum(ta, tb), axis=1)
    return (tmax >= np.maximum(tmin, 0)) & (tmin < tp)


def hidden_by_torus(cam, p, R, r, margin=0.08, samples=1500):
    """Ray marching against the implicit torus (axis z): hidden iff the ray is inside the solid
    torus somewhere before it comes within ``margin`` of p (the contour ray grazes p itself)."""
    o, d, tp = _rays(cam, p)
    t = np.linspace(0.0, 1.0, samples)[None, :] * np.maximum(tp - margin, 0)[:, None]
    q = o[:, None, :] + t[..., None] * d[:, None, :]
    f = (np.hypot(q[..., 0], q[..., 1]) - R) ** 2 + q[..., 2] ** 2 - (0.98 * r) ** 2
    return (f < 0).any(axis=1)


def piece_table(strokes):
    """Per stroke piece: (object, qi>0, 3D midpoint, 2D length)."""
    obj, hid, mid, length = [], [], [], []
    for s in strokes:
        if len(s.xy) < 2:
            continue
        n = len(s.xy) - 1
        obj.append(np.full(n, s.obj))
        hid.append(np.full(n, s.qi > 0))
        mid.append(0.5 * (s.xyz[1:] + s.xyz[:-1]))
        length.append(np.hypot(*np.diff(s.xy, axis=0).T))
    return (np.concatenate(obj), np.concatenate(hid), np.concatenate(mid), np.concatenate(length))


def _circle_hidden_fraction(ca, ra, cb, rb):
    """Fraction of circle B's circumference inside disk A (2D)."""
    dist = float(np.linalg.norm(np.asarray(cb) - np.asarray(ca)))
    c = (ra ** 2 - dist ** 2 - rb ** 2) / (2 * dist * rb)
    c = min(1.0, max(-1.0, c))
    return (math.pi - math.acos(c)) / math.pi


# ---------------------------------------------------------------- tests

def test_convex_sphere_off_axis_fully_visible():
    mesh = make_mesh(icosphere(4))
    cam = Camera(np.array([2.5, 1.2, 3.1]), np.zeros(3), np.array([0.0, 1.0, 0.0]), 800, 800, 35.0)
    strokes, _ = render_strokes(mesh, cam, ("contour",))
    total = sum(s.length() for s in strokes)
    visible = sum(s.length() for s in strokes if s.qi == 0)
    assert total > 0
    assert visible / total >= 0.999, [(s.qi, s.length()) for s in strokes]
    assert all(np.isfinite(s.xy).all() for s in strokes)


def test_two_spheres_orthographic_circle_overlap():
    """Rear sphere partly behind the front one: the hidden share of its contour equals the
    share of its image circle inside the front sphere's image disk."""
    ra, rb = 1.0, 0.8
    ca, cb = np.array([0.0, 0.0, 0.0]), np.array([1.3, 0.4, -3.0])
    mesh = make_mesh(icosphere(5, ra, ca), icosphere(5, rb, cb))
    cam = Camera(np.array([0.0, 0.0, 10.0]), np.zeros(3), np.array([0.0, 1.0, 0.0]), 1000, 1000, 30.0,
                 ortho=True, ortho_height=6.0)
    strokes, _ = render_strokes(mesh, cam, ("contour",))
    front = [s for s in strokes if s.obj == 0]
    rear = [s for s in strokes if s.obj == 1]
    assert front and rear
    assert all(s.qi == 0 for s in front)
    total = sum(s.length() for s in rear)
    hidden = sum(s.length() for s in rear if s.qi > 0)
    expect = _circle_hidden_fraction(ca[:2], ra, cb[:2], rb)
    assert 0.1 < expect < 0.5  # premise: a real partial overlap
    assert abs(hidden / total - expect) < 0.01, (hidden / total, expect)
    # a ray through the front ball crosses two of its surfaces
    assert {s.qi for s in rear} == {0, 2}


def test_two_spheres_perspective_analytic():
    ra, rb = 1.0, 1.0
    ca, cb = np.array([0.0, 0.0, 0.0]), np.array([1.1, -0.5, -2.5])
    mesh = make_mesh(icosphere(5, ra, ca), icosphere(5, rb, cb))
    cam = Camera(np.array([0.4, 0.3, 6.0]), np.array([0.5, -0.2, -1.0]), np.array([0.0, 1.0, 0.0]),
                 1000, 1000, 40.0)
    strokes, _ = render_strokes(mesh, cam, ("contour",))
    obj, hid, mid, length = piece_table(strokes)
    rear = obj == 1
    expect = hidden_by_sphere(cam, mid[rear], ca, ra)
    assert 0.05 < length[rear][expect].sum() / length[rear].sum() < 0.6  # premise
    mismatch = length[rear][expect != hid[rear]].sum() / length[rear].sum()
    assert mismatch < 0.01, mismatch
    assert not hid[obj == 0].any()


@pytest.mark.parametrize("eye", [(1.5, 2.0, 5.0), (-1.0, 0.5, 3.0), (3.0, 1.0, 4.0)])
def test_interpenetrating_spheres_hidden_inside(eye):
    """Two overlapping balls as two objects of one mesh: each contour is hidden where it runs
    inside the other ball or behind it (a contour point of A is hidden iff the segment eye -> p
    enters ball B)."""
    ca, cb = np.array([0.0, 0.0, 0.0]), np.array([1.2, 0.0, 0.0])
    mesh = make_mesh(icosphere(5, 1.0, ca), icosphere(5, 1.0, cb))
    cam = Camera(np.array(eye), np.array([0.6, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]), 1000, 1000, 50.0)
    strokes, _ = render_strokes(mesh, cam, ("contour",))
    obj, hid, mid, length = piece_table(strokes)
    for me, other in ((0, cb), (1, ca)):
        sel = obj == me
        expect = hidden_by_sphere(cam, mid[sel], other, 1.0)
        depth_inside = 1.0 - np.linalg.norm(mid[sel] - other, axis=1)
        assert length[sel][depth_inside > 0].sum() > 0.05 * length[sel].sum()  # premise
        # deeper than the mesh's chord sag (~1e-3) inside the other ball and drawn visible:
        wrong = (depth_inside > 0.005) & ~hid[sel]
        assert not wrong.any(), (
            f"object {me}: {length[sel][wrong].sum():.1f} px of contour inside the other ball "
            f"(up to {depth_inside[wrong].max():.4f} deep) drawn visible")
        mismatch = length[sel][expect != hid[sel]].sum() / length[sel].sum()
        assert mismatch < 0.01, (me, mismatch)


TORUS_R, TORUS_r = 1.0, 0.35


@pytest.fixture(scope="module")
def torus_mesh():
    t = trimesh.creation.torus(major_radius=TORUS_R, minor_radius=TORUS_r, major_sections=96,
                               minor_sections=48)
    return make_mesh(t)


@pytest.mark.parametrize("elevation", [0.0, 30.0, 60.0, 89.0])
def test_torus_elevations(torus_mesh, elevation):
    cam = orbit_camera(torus_mesh.vertices, 600, 600, (20.0, elevation), 35.0, up=(0.0, 0.0, 1.0))
    strokes, pipe = render_strokes(torus_mesh, cam, ("contour",))
    assert strokes
    for s in strokes:
        assert np.isfinite(s.xy).all() and np.isfinite(s.xyz).all() and np.isfinite(s.depth).all()
        assert s.qi >= 0
    total = sum(s.length() for s in strokes)
    visible = sum(s.length() for s in strokes if s.qi == 0)
    assert total > 0 and 0.3 < visible / total <= 1.0
    obj, hid, mid, length = piece_table(strokes)
    expect = hidden_by_torus(cam, mid, TORUS_R, TORUS_r)
    mismatch = length[expect != hid].sum() / length.sum()
    assert mismatch < 0.03, (elevation, mismatch, length[expect].sum() / length.sum(),
                             length[hid].sum() / length.sum())
    if elevation <= 30.0:
        # the hole's far rim is behind the near part of the tube: some contour must be hidden
        assert length[hid].sum() > 0.02 * length.sum()


def test_torus_side_on_cli(tmp_path):
    t = trimesh.creation.torus(major_radius=1.0, minor_radius=0.35)
    path = write_obj(tmp_path / "torus.obj", trimesh_parts(t))
    doc = npr_json(path, "--view", "0,0", "--up", "0,0,1", "--size", "300x300", tmp_path=tmp_path)
    assert doc["strokes"]
    for s in doc["strokes"]:
        assert all(math.isfinite(v) for pt in s["points"] for v in pt)


def test_sphere_behind_flat_box_is_hidden():
    """A large flat box in front of a sphere hides the covered part of the sphere's contour
    (the occluder shares no vertex with the contour's faces, so it must count)."""
    lo, hi = np.array([-3.0, -3.0, -0.1]), np.array([0.2, 3.0, 0.1])
    box = trimesh.creation.box(bounds=np.stack([lo, hi]))
    sph = icosphere(4, 1.0, (0.0, 0.0, -3.0))
    cam = Camera(np.array([0.0, 0.0, 6.0]), np.array([0.0, 0.0, -1.0]), np.array([0.0, 1.0, 0.0]),
                 800, 800, 40.0)
    mesh = make_mesh(box, sph)
    strokes, _ = render_strokes(mesh, cam, ("contour",))
    obj, hid, mid, length = piece_table(strokes)
    sel = obj == 1
    expect = hidden_by_box(cam, mid[sel], lo, hi)
    assert 0.3 < length[sel][expect].sum() / length[sel].sum() < 0.7  # premise
    mismatch = length[sel][expect != hid[sel]].sum() / length[sel].sum()
    assert mismatch < 0.01, mismatch


def test_sphere_behind_box_same_object():
    """The same scene with box and sphere in one object (one vertex list)."""
    lo, hi = np.array([-3.0, -3.0, -0.1]), np.array([0.2, 3.0, 0.1])
    box = trimesh.creation.box(bounds=np.stack([lo, hi]))
    sph = icosphere(4, 1.0, (0.0, 0.0, -3.0))
    both = trimesh.util.concatenate([box, sph])
    mesh = make_mesh(both)
    cam = Camera(np.array([0.0, 0.0, 6.0]), np.array([0.0, 0.0, -1.0]), np.array([0.0, 1.0, 0.0]),
                 800, 800, 40.0)
    strokes, _ = render_strokes(mesh, cam, ("contour",))
    obj, hid, mid, length = piece_table(strokes)
    sel = mid[:, 2] < -1.5  # the sphere's contour
    expect = hidden_by_box(cam, mid[sel], lo, hi)
    mismatch = length[sel][expect != hid[sel]].sum() / length[sel].sum()
    assert mismatch < 0.01, mismatch


def test_camera_near_surface():
    mesh = make_mesh(icosphere(5))
    eye_d = 1.2
    cam = Camera(np.array([0.0, 0.0, eye_d]), np.zeros(3), np.array([0.0, 1.0, 0.0]), 1000, 1000, 120.0)
    strokes, _ = render_strokes(mesh, cam, ("contour",))
    assert len(strokes) == 1 and strokes[0].closed and strokes[0].qi == 0
    xy = strokes[0].xy
    assert np.isfinite(xy).all()
    radius = 500.0 * math.tan(math.asin(1.0 / eye_d)) / math.tan(math.radians(60.0))
    r = np.hypot(*(xy - 500.0).T)
    assert np.abs(r - radius).max() < 1.0, (r.min(), r.max(), radius)


def test_camera_near_torus_surface_no_crash(torus_mesh):
    # eye just outside the tube, looking along it
    eye = np.array([TORUS_R + TORUS_r + 0.02, 0.0, 0.0])
    cam = Camera(eye, np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0]), 400, 400, 90.0)
    strokes, _ = render_strokes(torus_mesh, cam, ("contour",))
    assert strokes
    for s in strokes:
        assert np.isfinite(s.xy).all() and np.isfinite(s.depth).all()
        assert (s.depth > 0).all()


def _subdivided_box(offset):
    box = trimesh.creation.box()
    v, f = box.vertices, box.faces
    for _ in range(2):
        v, f = trimesh.remesh.subdivide(v, f)
    return trimesh.Trimesh(np.asarray(v) + offset, f, process=False)


def _coincident_boxes():
    view = np.array([-1.0, -0.7, -1.3])
    view /= np.linalg.norm(view)
    front, back = _subdivided_box(np.zeros(3)), _subdivided_box(3.0 * view)
    mesh = make_mesh(front, back)
    cam = Camera(-6.0 * view, np.zeros(3), np.array([0.0, 1.0, 0.0]), 600, 600, 30.0, ortho=True,
                 ortho_height=3.0)
    strokes, _ = render_strokes(mesh, cam, ("silhouette", "crease", "contour"))
    return strokes


def _dist_to_polylines(pts, polylines):
    best = np.full(len(pts), np.inf)
    for xy in polylines:
        a, b = xy[:-1], xy[1:]
        ab = b - a
        t = np.clip(np.einsum("pij,ij->pi", pts[:, None, :] - a[None], ab) /
                    np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300), 0, 1)
        d = np.linalg.norm(pts[:, None, :] - (a[None] + t[..., None] * ab[None]), axis=2).min(axis=1)
        best = np.minimum(best, d)
    return best


def test_coincident_image_lines_no_crash():
    """Two identical boxes exactly behind each other along an orthographic view direction:
    their outlines coincide in the image. No crash; the back box's inner edges are hidden."""
    strokes = _coincident_boxes()
    assert strokes
    for s in strokes:
        assert np.isfinite(s.xy).all() and np.isfinite(s.xyz).all()
    front_len = sum(s.length() for s in strokes if s.obj == 0)
    front_vis = sum(s.length() for s in strokes if s.obj == 0 and s.qi == 0)
    assert front_len > 0 and front_vis > 0.5 * front_len  # 9 of the 12 edges face the camera
    outline = [s.xy for s in strokes if s.obj == 0 and s.kind == "silhouette" and s.qi == 0]
    assert outline
    back_inner = [s for s in strokes if s.obj == 1 and s.kind != "silhouette"]
    assert back_inner and all(s.qi > 0 for s in back_inner)


def test_coincident_image_lines_back_box_hidden():
    """... and the back box's outline, exactly behind the front box's outline, is hidden too
    (otherwise the same line is drawn twice, once by each box)."""
    strokes = _coincident_boxes()
    back_len = sum(s.length() for s in strokes if s.obj == 1)
    visible_back = [s for s in strokes if s.obj == 1 and s.qi == 0]
    outline = [s.xy for s in strokes if s.obj == 0 and s.kind == "silhouette" and s.qi == 0]
    detail = [(s.kind, round(s.length(), 1),
               float(_dist_to_polylines(s.xy, outline).max())) for s in visible_back]
    back_vis = sum(s.length() for s in visible_back)
    assert back_vis / back_len < 0.02, f"visible back-box strokes (kind, px, max px from front outline): {detail}"


@pytest.fixture(scope="module")
def two_sphere_obj(tmp_path_factory):
    path = tmp_path_factory.mktemp("vis") / "two_spheres.obj"
    return write_obj(path, trimesh_parts(icosphere(3, 1.0, (0, 0, 0)), icosphere(3, 0.8, (1.3, 0.4, -3)),
                                         names=["front", "rear"]))


def test_json_qi_for_every_stroke(two_sphere_obj, tmp_path):
    doc = npr_json(two_sphere_obj, "--eye", "0,0,10", "--target", "0,0,-1", "--size", "400x400",
                   "--hidden", tmp_path=tmp_path)
    assert doc["strokes"]
    for s in doc["strokes"]:
        assert isinstance(s["qi"], int) and s["qi"] >= 0
        assert s["type"] in ("contour", "silhouette", "boundary", "crease")
        assert isinstance(s["closed"], bool)
        assert len(s["points"]) == len(s["depth"]) == len(s["face"]) >= 2
    assert any(s["qi"] > 0 for s in doc["strokes"])
    assert any(s["qi"] == 0 for s in doc["strokes"])


def test_hidden_flag_svg_second_dashed_layer(two_sphere_obj, tmp_path):
    out = tmp_path / "h.svg"
    npr("render", two_sphere_obj, "-o", out, "--eye", "0,0,10", "--target", "0,0,-1",
        "--size", "400x400", "--hidden", check=True)
    svg = out.read_text()
    groups = re.findall(r'<g id="(layer\d+)" inkscape:groupmode="layer"[^>]*>(.*?)</g>', svg, re.S)
    assert len(groups) >= 2, svg[:500]
    hidden_body = groups[-1][1]
    elements = re.findall(r"<(polyline|polygon|path) [^>]*>", hidden_body)
    assert len(elements) >= 10, "hidden layer should be cut into many dashes"
    lengths = []
    for pts in re.findall(r'<polyline [^>]*points="([^"]+)"', hidden_body):
        xy = np.array([[float(v) for v in p.split(",")] for p in pts.split()])
        lengths.append(stroke_length(xy))
    if lengths:
        assert np.median(lengths) < 6.0, np.median(lengths)  # dash 4 px, gap 3 px
    # the default run (no --hidden) has no such layer
    plain = tmp_path / "p.svg"
    npr("render", two_sphere_obj, "-o", plain, "--eye", "0,0,10", "--target", "0,0,-1",
        "--size", "400x400", check=True)
    assert plain.read_text().count('inkscape:groupmode="layer"') == len(groups) - 1
