"""Open meshes (hemisphere), flipped faces, non-manifold edges."""

from __future__ import annotations

import json

import numpy as np
import pytest

from nprcli.camera import Camera
from nprcli.mesh.shapes import icosphere
from tests.support import npr, write_obj

from ._util import UP_Y, UP_Z, assert_finite, hausdorff, mesh_of, render, total_length, uv_sphere


@pytest.fixture(scope="module")
def hemisphere():
    v, f = uv_sphere(32, 64)
    keep = (v[f][:, :, 2] >= -1e-12).all(axis=1)
    return mesh_of((v, f[keep]))


@pytest.mark.parametrize("ortho", [True, False], ids=["ortho", "persp"])
def test_hemisphere_contour_ends_on_boundary(hemisphere, ortho):
    """Dome z >= 0 (open at the equator) seen from 30 degrees above the -y side. Expected: one
    open visible contour (the dome's outline) whose two ends lie on the rim (z = 0) near the
    analytic rim contour points (±1, 0, 0) (ortho) or (±sqrt(1 - y0²), y0, 0), y0 = −1/|eye_y|
    (perspective: n·(C − x) = 0 on the rim), within one rim segment (2π/64: the rim vertices'
    normals average only the faces above them, so they tilt up and the zero of d moves); the rim split
    exactly there (a T-junction) into two strokes: the near half
    (y < 0) visible, the far half (y > 0) behind the dome with QI 1, of similar length."""
    e = np.radians(30.0)
    eye = 10.0 * np.array([0.0, -np.cos(e), np.sin(e)])
    cam = Camera(eye, np.zeros(3), UP_Z, 400, 400, ortho=ortho, ortho_height=3.0, fov_deg=20.0)
    strokes, _ = render(hemisphere, cam, ("contour", "boundary"))
    assert_finite(strokes)
    contour = [s for s in strokes if s.kind == "contour"]
    rim = [s for s in strokes if s.kind == "boundary"]
    assert len(contour) == 1 and not contour[0].closed and contour[0].qi == 0
    c = contour[0]
    ends = c.xyz[[0, -1]]
    assert np.abs(ends[:, 2]).max() < 1e-12
    y0 = 0.0 if ortho else 1.0 / eye[1]
    want = np.array([[-np.sqrt(1 - y0 ** 2), y0, 0.0], [np.sqrt(1 - y0 ** 2), y0, 0.0]])
    ends = ends[np.argsort(ends[:, 0])]
    assert np.linalg.norm(ends - want, axis=1).max() < 2 * np.pi / 64, (ends, want)
    assert sorted(s.qi for s in rim) == [0, 1], [(s.qi, s.length()) for s in rim]
    near = next(s for s in rim if s.qi == 0)
    far = next(s for s in rim if s.qi == 1)
    assert near.xyz[:, 1].mean() < 0 < far.xyz[:, 1].mean()
    # the rim's split points are at the contour's ends, up to where the faceted dome really
    # starts to cover the rim (rays test the mesh; the interpolated contour is smoother):
    # within one rim segment in the image
    seg_px = 2 * np.pi / 64 * 400 / 3.0 * 1.1
    for s in rim:
        d = np.linalg.norm(s.xy[[0, -1]][:, None] - c.xy[[0, -1]][None], axis=2)
        assert d.min(axis=1).max() < seg_px
    assert 0.8 < near.length() / far.length() < 1.25


def test_flipped_faces_independent_set_exact():
    """icosphere(4) with an independent set of faces (no two share a vertex; 13% of faces)
    reversed. Cleaning re-orients them, so the contour stays where the consistently wound
    sphere's is: one closed visible loop, within 0.5 px."""
    v, f = icosphere(4)
    rng = np.random.default_rng(0)
    used = np.zeros(len(v), bool)
    flip = []
    for k in rng.permutation(len(f)):
        if not used[f[k]].any():
            flip.append(k)
            used[f[k]] = True
    ff = f.copy()
    ff[flip] = ff[flip][:, ::-1]
    cam = Camera(np.array([2.5, 1.2, 3.1]), np.zeros(3), UP_Y, 800, 800, fov_deg=35.0)
    ref, _ = render(mesh_of((v, f)), cam)
    got, _ = render(mesh_of((v, ff)), cam)
    assert_finite(got)
    assert len(got) == 1 and got[0].closed and got[0].qi == 0
    assert hausdorff(got[0].xy, ref[0].xy) < 0.5


def _render_randomly_flipped():
    """icosphere(4) with a random 10% of faces reversed, and the clean one: (ref, got) strokes."""
    v, f = icosphere(4)
    rng = np.random.default_rng(0)
    ff = f.copy()
    sel = rng.random(len(f)) < 0.1
    ff[sel] = ff[sel][:, ::-1]
    cam = Camera(np.array([2.5, 1.2, 3.1]), np.zeros(3), UP_Y, 800, 800, fov_deg=35.0)
    ref, _ = render(mesh_of((v, f)), cam)
    got, _ = render(mesh_of((v, ff)), cam)
    return ref, got


def test_flipped_faces_random_10_percent():
    """icosphere(4) with a random 10% of faces reversed. What is reasonable: the renderer
    already recognises winding flips per edge (edge_cos_dihedral), so an orientation-independent
    result, one closed visible contour on the sphere, is the expectation (cleaning re-orients
    the faces consistently and outward)."""
    ref, got = _render_randomly_flipped()
    assert_finite(got)  # no NaN whatever happens
    assert len(got) == 1 and got[0].closed and got[0].qi == 0, [(s.qi, s.closed, round(s.length(), 1)) for s in got]
    assert hausdorff(got[0].xy, ref[0].xy) < 0.5


def test_flipped_faces_random_10_percent_no_nan_and_main_loop():
    """Same mesh: whatever spurious loops appear, no NaN, and the longest contour stroke still
    follows the sphere's contour (within 15 px, see above) over at least 95% of its points."""
    ref, got = _render_randomly_flipped()
    assert_finite(got)
    main = max(got, key=lambda s: s.length())
    assert main.length() > 0.95 * ref[0].length()
    from scipy.spatial import cKDTree

    d, _ = cKDTree(ref[0].xy).query(main.xy)
    assert np.quantile(d, 0.95) < 15.0


def _fins():
    """Three triangles sharing the edge A=(0,0,-1) B=(0,0,1), apexes at 0/120/240 degrees."""
    ang = np.radians([0.0, 120.0, 240.0])
    v = np.array([[0, 0, -1], [0, 0, 1]] + [[np.cos(a), np.sin(a), 0] for a in ang], float)
    f = np.array([[0, 1, 2], [0, 1, 3], [0, 1, 4]])
    return v, f


def test_nonmanifold_fins_info(tmp_path):
    """npr info: one non-manifold edge, 6 boundary edges, 3 faces, nothing dropped."""
    v, f = _fins()
    path = write_obj(tmp_path / "fins.obj", [("fins", v, f)])
    doc = json.loads(npr("info", path, "--json", check=True).stdout)
    assert (doc["faces"], doc["nonmanifold_edges"], doc["boundary_edges"]) == (3, 1, 6)
    assert doc["degenerate_faces_dropped"] == doc["duplicate_faces_dropped"] == 0


@pytest.mark.parametrize("ortho", [True, False], ids=["ortho", "persp"])
def test_nonmanifold_fins_render(ortho):
    """Fins seen from above (+z, slightly tilted): every fin's two boundary edges are drawn
    (visible: nothing covers them from above), total visible boundary ink equals the sum of
    the six boundary edges' projected lengths; the shared spine (3 faces) is not a boundary."""
    v, f = _fins()
    cam = Camera(np.array([0.3, 0.2, 6.0]), np.zeros(3), UP_Y, 400, 400, fov_deg=40.0, ortho=ortho,
                 ortho_height=3.0)
    strokes, _ = render(mesh_of((v, f)), cam, ("contour", "boundary", "crease", "silhouette"))
    assert_finite(strokes)
    bnd = [s for s in strokes if s.kind == "boundary"]
    assert bnd
    expect = 0.0
    for apex in range(2, 5):
        for end in (0, 1):
            xy, _ = cam.project(v[[apex, end]])
            expect += float(np.hypot(*(xy[1] - xy[0])))
    assert abs(total_length(bnd) - expect) < 1e-6, (total_length(bnd), expect)
    # the spine is not drawn as a boundary: no boundary point strictly inside it
    spine = np.concatenate([s.xyz for s in bnd])
    on_spine = (np.hypot(spine[:, 0], spine[:, 1]) < 1e-12) & (np.abs(spine[:, 2]) < 1 - 1e-9)
    assert not on_spine.any()
