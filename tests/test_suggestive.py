"""Suggestive contours (DeCarlo et al. 2003) on analytic shapes and the real bunny."""


import numpy as np
import pytest

from nprcli.camera import orbit_camera
from nprcli.lines.chains import chain_segments
from nprcli.lines.features import TYPE_CODE
from nprcli.lines.suggestive import SC_MIN_LENGTH_PX, radial_curvature, suggestive_segments
from nprcli.mesh import shapes
from nprcli.mesh.curvature import LINE_SMOOTH, vertex_curvatures
from tests.support import MODELS  # ../shared/models or $NPR_MODELS

VIEWS = [(0, 0), (35, 20), (120, -40), (200, 70), (300, 10)]


@pytest.mark.parametrize("smooth", [0.0, LINE_SMOOTH])
def test_sphere_has_no_suggestive_contours(smooth):
    mesh = shapes.as_mesh(shapes.icosphere(4, 2.0))
    c = vertex_curvatures(mesh, smooth=smooth)
    for view in VIEWS:
        cam = orbit_camera(mesh.vertices, 800, 800, view=view)
        assert len(suggestive_segments(mesh, c, cam)) == 0
        # convex everywhere: not even a zero crossing of kr before any filter
        kr, *_ = radial_curvature(c, cam.view_vectors(mesh.vertices) /
                                  np.linalg.norm(cam.view_vectors(mesh.vertices), axis=1, keepdims=True))
        assert kr.min() > -1e-12


def test_torus_suggestive_contours_only_on_the_inner_part():
    R, r = 1.0, 0.4
    mesh = shapes.as_mesh(shapes.torus(R, r, 160, 64))
    c = vertex_curvatures(mesh)
    found = 0
    for view in [(0, 20), (30, 40), (0, 60), (70, 10)]:
        cam = orbit_camera(mesh.vertices, 800, 800, view=view, up=(0, 0, 1))
        # a clean torus is mildly saddle-shaped: below the default (tuned for scans) threshold
        seg = suggestive_segments(mesh, c, cam, threshold=0.1)
        if len(seg) == 0:
            continue
        found += 1
        assert np.all(seg.kind == TYPE_CODE["suggestive"])
        rho = np.hypot(seg.p[..., 0], seg.p[..., 1])
        assert rho.max() < R                              # inner half: Gaussian curvature < 0
        assert np.all(seg.front)
        # on the zero set of kr, increasing toward the viewer, facing the viewer
        view_v = cam.view_vectors(seg.p.reshape(-1, 3))
        view_v /= np.linalg.norm(view_v, axis=1, keepdims=True)
        assert np.all((seg.normal.reshape(-1, 3) * view_v).sum(1) > 0.1)
    assert found >= 2


def test_segments_chain_through_shared_edge_keys():
    """Every interior endpoint key is shared by exactly two segments (bit-identical points)."""
    mesh = shapes.as_mesh(shapes.torus(1.0, 0.4, 160, 64))
    c = vertex_curvatures(mesh)
    cam = orbit_camera(mesh.vertices, 800, 800, view=(30, 40), up=(0, 0, 1))
    seg = suggestive_segments(mesh, c, cam, threshold=0.1, min_length_px=0)
    keys, first, counts = np.unique(seg.keys.reshape(-1), return_index=True, return_counts=True)
    assert counts.max() <= 2
    pts = seg.p.reshape(-1, 3)
    flat = seg.keys.reshape(-1)
    for k in keys[counts == 2][:200]:
        a, b = np.flatnonzero(flat == k)
        assert np.array_equal(pts[a], pts[b])


def load(name):
    from nprcli.mesh.load import load_objects
    from nprcli.mesh.mesh import Mesh
    path = MODELS / name
    if not path.exists():
        raise FileNotFoundError(f"test model missing: {name}")
    return Mesh.from_objects(load_objects(path))


def chain_lengths_px(seg, cam):
    pl = chain_segments(seg)
    xy, _ = cam.project(pl.points)
    return np.array([np.hypot(*np.diff(xy[pl.offsets[i]:pl.offsets[i + 1]], axis=0).T).sum()
                     for i in range(len(pl))])


def test_bunny_suggestive_contours_are_few_and_long():
    mesh = load("stanford-bunny.obj")
    cam = orbit_camera(mesh.vertices, 1024, 1024)
    c = vertex_curvatures(mesh, mesh.corner_normals(), smooth=LINE_SMOOTH)
    seg = suggestive_segments(mesh, c, cam)
    lengths = chain_lengths_px(seg, cam)
    # looked at: ~25 chains, median ~80 px, the longest > 200 px (neck, ears, haunch)
    assert 8 <= len(lengths) <= 60
    assert lengths.min() >= SC_MIN_LENGTH_PX - 1e-6
    assert np.median(lengths) > 40
    assert lengths.max() > 150
    # the raw (unfiltered) zero set is a scribble: the filters remove most of it
    raw = suggestive_segments(mesh, c, cam, threshold=0.0, cos_min=-1.0, min_length_px=0, hysteresis=0.0)
    assert len(raw) > 2.5 * len(seg)


def test_nefertiti_speed_and_count():
    import time
    mesh = load("nefertiti.obj")
    cam = orbit_camera(mesh.vertices, 1024, 1024, up=(0, 0, 1))
    cn = mesh.corner_normals()
    t = time.perf_counter()
    c = vertex_curvatures(mesh, cn, smooth=LINE_SMOOTH)
    seg = suggestive_segments(mesh, c, cam)
    elapsed = time.perf_counter() - t
    assert elapsed < 3.0                                  # ~0.5 s on an idle machine
    assert 10 <= len(chain_lengths_px(seg, cam)) <= 80
