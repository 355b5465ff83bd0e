"""Curvature carried to a refinement's new vertices (mesh/curvature_transfer), checked against
the shapes' own curvature, and the normal smoothing against a dense reference."""

import numpy as np
import pytest

import nprcli
from nprcli.camera import orbit_camera
from nprcli.mesh import shapes
from nprcli.mesh.curvature import LINE_SMOOTH, Curvature, _smooth_corner_normals, vertex_curvatures
from nprcli.mesh.curvature_transfer import carried_curvature
from nprcli.mesh.refine import refine_near_contours
from tests.support import MODELS
from tests.test_curvature import tube


def _refined(mesh, tolerance=0.01, size=800):
    cam = orbit_camera(mesh.vertices, size, size, view=(30.0, 20.0))
    r = refine_near_contours(mesh, mesh.corner_normals(), np.zeros(0, np.int64), cam, tolerance)
    assert r.levels >= 2 and len(r.vertex_parents) == r.levels
    assert sum(len(p) for p in r.vertex_parents) == len(r.mesh.vertices) - len(mesh.vertices)
    return r


def _frames_ok(c: Curvature, rows):
    for a, b in ((c.d1, c.d2), (c.d1, c.normal), (c.d2, c.normal)):
        assert np.abs((a[rows] * b[rows]).sum(1)).max() < 1e-9
    for a in (c.d1, c.d2, c.normal):
        assert np.allclose(np.linalg.norm(a[rows], axis=1), 1.0)
    assert np.all(c.k1[rows] >= c.k2[rows])
    assert all(np.isfinite(a[rows]).all() for a in (c.k1, c.k2, c.d1, c.d2, c.normal, c.dcurv))


def test_sphere_new_vertices_keep_one_over_r():
    radius = 1.5
    mesh = shapes.as_mesh(shapes.icosphere(3, radius))
    base = vertex_curvatures(mesh)
    r = _refined(mesh)
    c = carried_curvature(base, r.vertex_parents)
    nv = len(mesh.vertices)
    new = np.arange(nv, len(r.mesh.vertices))
    for name in ("k1", "k2", "d1", "d2", "normal", "dcurv", "area"):   # old vertices: the mesh's own
        assert np.array_equal(getattr(c, name)[:nv], getattr(base, name))
    _frames_ok(c, new)
    k = 1.0 / radius
    assert np.abs(c.k1[new] - k).max() < 0.08 * k and np.abs(c.k2[new] - k).max() < 0.08 * k
    radial = r.mesh.vertices[new] / np.linalg.norm(r.mesh.vertices[new], axis=1, keepdims=True)
    assert np.abs((c.normal[new] * radial).sum(1)).min() > 0.99
    assert np.all(c.area[new] == 0) and c.typical() == base.typical()   # the mesh's scale, unrefined


def test_cylinder_new_vertices_curve_around_the_axis_only():
    """Ends whose principal directions point opposite ways (d1 and -d1) still give the
    circumference as d1 and the axis as d2: the tensor is averaged, not the directions."""
    rad = 0.5
    mesh = tube(rad, sections=24, rings=12)
    base = vertex_curvatures(mesh)
    flipped = Curvature(base.k1, base.k2, base.d1.copy(), base.d2.copy(), base.normal, base.dcurv.copy(),
                        base.area)
    flipped.d1[1::2] *= -1          # the same tensors, in frames of the other handedness on every other vertex
    flipped.d2[1::2] *= -1
    flipped.dcurv[1::2] *= -1       # C is odd in the frame: C(-x, -x, -x) = -C(x, x, x)
    r = _refined(mesh, tolerance=0.005)
    nv = len(mesh.vertices)
    side = np.flatnonzero(np.abs(r.mesh.vertices[:, 2]) < 0.7)   # ends two rings from the open rims
    side = side[side >= nv]
    assert len(side) > 20
    for curv in (base, flipped):
        c = carried_curvature(curv, r.vertex_parents)
        _frames_ok(c, side)
        assert np.allclose(c.k1[side], 1.0 / rad, rtol=0.02)
        assert np.abs(c.k2[side]).max() < 0.02
        assert np.abs(c.d2[side, 2]).min() > 0.99                 # no curvature along the axis
        assert np.abs(c.dcurv[side]).max() < 1e-9                  # constant curvature: no derivative


def test_torus_derivative_tensor_follows_the_tube():
    """On a torus C122 = D_d1 k2 varies around the tube: new vertices carry it, signed by
    their own d1."""
    R, rr = 1.0, 0.3
    mesh = shapes.as_mesh(shapes.torus(R, rr, 96, 40))
    base = vertex_curvatures(mesh)
    r = _refined(mesh)
    c = carried_curvature(base, r.vertex_parents)
    new = np.arange(len(mesh.vertices), len(r.mesh.vertices))
    v = r.mesh.vertices[new]
    w = np.arctan2(v[:, 2], np.hypot(v[:, 0], v[:, 1]) - R)
    u = np.arctan2(v[:, 1], v[:, 0])
    c122 = -(R / rr) * np.sin(w) / (R + rr * np.cos(w)) ** 2
    dw = np.stack([-np.sin(w) * np.cos(u), -np.sin(w) * np.sin(u), np.cos(w)], 1)
    sign = np.sign((c.d1[new] * dw).sum(1))
    assert np.abs(sign * c.dcurv[new, 2] - c122).max() < 0.06 * np.abs(c122).max()
    assert np.abs(c.k2[new] - np.cos(w) / (R + rr * np.cos(w))).max() < 0.05


def test_nothing_new_is_the_same_curvature():
    mesh = shapes.as_mesh(shapes.icosphere(2, 1.0))
    base = vertex_curvatures(mesh)
    assert carried_curvature(base, ()) is base
    assert carried_curvature(base, (np.zeros((0, 2), np.int64),)) is base


def test_degenerate_ends_give_finite_frames():
    """Ends with opposite normals (a fold) or a d1 along the new normal still give a unit,
    orthonormal frame and finite values."""
    n = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
    d1 = np.array([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    d2 = np.cross(n, d1)
    base = Curvature(np.array([2.0, 1.0, 0.5]), np.array([0.0, -1.0, 0.0]), d1, d2, n, np.ones((3, 4)),
                     np.ones(3))
    c = carried_curvature(base, (np.array([[0, 1], [0, 2]]),))
    _frames_ok(c, np.array([3, 4]))


def _dense_smoothing(mesh, N, rounds):
    """The one-ring averaging written as a dense matrix, corner group by corner group."""
    flat = N.reshape(-1, 3)
    groups = {}
    gid = np.array([groups.setdefault((int(v), tuple(flat[i])), len(groups))
                    for i, v in enumerate(mesh.faces.reshape(-1))]).reshape(-1, 3)
    A = np.eye(len(groups))
    for g in gid:
        for i in range(3):
            for j in range(3):
                if i != j:
                    A[g[i], g[j]] += 1.0
    gn = np.zeros((len(groups), 3))
    gn[gid.reshape(-1)] = flat
    for _ in range(rounds):
        gn = A @ gn / A.sum(1, keepdims=True)
        gn /= np.linalg.norm(gn, axis=1, keepdims=True)
    return gn[gid]


@pytest.mark.parametrize("shape", ["cylinder", "octahedron"])
def test_smoothing_matches_a_dense_reference(shape):
    v, f = shapes.cylinder(1.0, 2.0, 12) if shape == "cylinder" else shapes.icosphere(0, 1.0)
    mesh = shapes.as_mesh((v, f))
    cn = mesh.corner_normals(mesh.crease_edges(30.0))     # split at the rims: groups per side
    want = _dense_smoothing(mesh, np.asarray(cn), 5)
    for normals in (cn, np.asarray(cn)):                  # by table rows, or by corners
        got = _smooth_corner_normals(mesh, normals, 5)
        assert np.abs(got - want).max() < 1e-12


def test_suggestive_curvature_is_the_mesh_s_at_every_size():
    """The pipeline's curvature is made once on the loaded mesh: the refined surface of a bigger
    image carries it, so the old vertices' curvature does not depend on the image size."""
    from nprcli.pipeline import Features, Pipeline
    mesh = nprcli.load(MODELS / "spot.obj")
    got = []
    for size in (400, 1600):
        cam = orbit_camera(mesh.vertices, size, size, view=(30.0, 20.0))
        pipe = Pipeline(mesh, cam, Features(types=("contour", "suggestive"), refine_tolerance=0.05))
        c = pipe.curvature
        assert pipe.working_surface.view_dependent and len(c.k1) == len(pipe.surface.vertices)
        got.append(c)
    nv = len(mesh.vertices)
    assert np.array_equal(got[0].k1[:nv], got[1].k1[:nv]) and np.array_equal(got[0].dcurv[:nv], got[1].dcurv[:nv])
    ref = vertex_curvatures(mesh, Pipeline(mesh, cam, Features()).corner_normals, smooth=LINE_SMOOTH)
    assert np.array_equal(got[0].k1[:nv], ref.k1)


def _apart(mesh, copies=4, gap=3.0):
    """``copies`` translated copies of a mesh side by side, as one object."""
    from nprcli.mesh.shapes import as_mesh
    step = gap * float(np.ptp(mesh.vertices[:, 0]))
    v = np.concatenate([mesh.vertices + [k * step, 0.0, 0.0] for k in range(copies)])
    f = np.concatenate([mesh.faces + k * len(mesh.vertices) for k in range(copies)])
    return as_mesh((v, f))


def test_smoothing_is_relative_to_a_part_not_the_scene():
    """A scene of parts merged into one object smooths each part as much as the part alone: the
    rounds come from the largest part's diagonal (the scene's would be several times more)."""
    from nprcli.mesh.curvature import part_diagonal, smoothing_iterations
    one = nprcli.load(MODELS / "spot.obj")
    many = _apart(one)
    assert part_diagonal(one) == one.diagonal
    assert np.isclose(part_diagonal(many), one.diagonal, rtol=1e-9)
    assert many.diagonal > 3 * one.diagonal
    assert smoothing_iterations(many, LINE_SMOOTH) == smoothing_iterations(one, LINE_SMOOTH)
    a = vertex_curvatures(one, smooth=LINE_SMOOTH)
    b = vertex_curvatures(many, smooth=LINE_SMOOTH)
    nv = len(one.vertices)
    for k in range(4):   # every copy: the part's own curvature
        assert np.allclose(b.k1[k * nv:(k + 1) * nv], a.k1, rtol=1e-9, atol=1e-9)


def test_blocks_give_the_whole_mesh_s_curvature(monkeypatch):
    """The per-face passes in blocks (big meshes) sum the same terms in another order only."""
    from nprcli.mesh import curvature
    mesh = nprcli.load(MODELS / "spot.obj")
    cn = mesh.corner_normals(mesh.crease_edges(30.0))
    whole = vertex_curvatures(mesh, cn, smooth=LINE_SMOOTH)
    monkeypatch.setattr(curvature, "BLOCK_FACES", 1000)
    assert len(curvature._blocks(len(mesh.faces))) > 3
    parts = vertex_curvatures(mesh, cn, smooth=LINE_SMOOTH)
    scale = np.abs(whole.k1).max()
    for name in ("k1", "k2", "dcurv"):
        assert np.allclose(getattr(parts, name), getattr(whole, name), rtol=1e-9, atol=1e-9 * scale * 10)
    assert np.allclose(np.abs((parts.d1 * whole.d1).sum(1)), 1.0, atol=1e-6)
    assert np.array_equal(parts.area > 0, whole.area > 0)
