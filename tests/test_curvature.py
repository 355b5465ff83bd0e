"""Curvature tensors (Rusinkiewicz 2004) and ridges/valleys on shapes with known curvature."""

import numpy as np
import pytest

from nprcli.lines.features import TYPE_CODE
from nprcli.lines.ridges import ridge_valley_segments
from nprcli.mesh import shapes
from nprcli.mesh.curvature import LINE_SMOOTH, vertex_curvatures


def tube(radius=0.5, height=4.0, sections=64, rings=40):
    """An open cylinder along z with interior rings (shapes.cylinder has vertices only at the rims)."""
    a = np.linspace(0, 2 * np.pi, sections, endpoint=False)
    z = np.linspace(-height / 2, height / 2, rings)
    v = np.stack([np.tile(radius * np.cos(a), rings), np.tile(radius * np.sin(a), rings),
                  np.repeat(z, sections)], axis=1)
    i, j = np.meshgrid(np.arange(rings - 1), np.arange(sections), indexing="ij")
    p = i * sections + j
    q = i * sections + (j + 1) % sections
    f = np.concatenate([np.stack([p, q, q + sections], -1).reshape(-1, 3),
                        np.stack([p, q + sections, p + sections], -1).reshape(-1, 3)])
    return shapes.as_mesh((v, f))


@pytest.mark.parametrize("radius", [0.5, 2.0])
def test_sphere_curvature_is_one_over_r(radius):
    mesh = shapes.as_mesh(shapes.icosphere(4, radius))
    c = vertex_curvatures(mesh)
    k = 1.0 / radius
    assert c.k1.shape == (len(mesh.vertices),) and c.dcurv.shape == (len(mesh.vertices), 4)
    assert np.all(c.k1 >= c.k2)
    for ki in (c.k1, c.k2):
        rel = np.abs(ki - k) / k
        assert np.median(rel) < 0.03 and rel.max() < 0.08
    assert abs(np.mean(c.mean) - k) / k < 0.01
    assert abs(c.typical() - k) / k < 0.03
    # frames are orthonormal and tangent
    for a, b in ((c.d1, c.d2), (c.d1, c.normal), (c.d2, c.normal)):
        assert np.abs((a * b).sum(1)).max() < 1e-9
    assert np.allclose(np.linalg.norm(c.d1, axis=1), 1.0)


def test_cylinder_side():
    r = 0.5
    mesh = tube(r)
    c = vertex_curvatures(mesh)
    side = np.abs(mesh.vertices[:, 2]) < 1.5           # away from the open ends
    assert np.allclose(c.k1[side], 1.0 / r, rtol=1e-3)
    assert np.abs(c.k2[side]).max() < 1e-3
    assert np.abs(c.d2[side, 2]).min() > 0.999          # zero curvature along the axis
    assert np.abs(c.dcurv[side]).max() < 1e-2           # constant curvature: no derivative


def test_torus_curvature_and_derivative():
    R, r = 1.0, 0.3
    mesh = shapes.as_mesh(shapes.torus(R, r, 200, 80))
    c = vertex_curvatures(mesh)
    v = mesh.vertices
    w = np.arctan2(v[:, 2], np.hypot(v[:, 0], v[:, 1]) - R)
    assert np.abs(c.k1 - 1 / r).max() < 0.02 / r
    assert np.abs(c.k2 - np.cos(w) / (R + r * np.cos(w))).max() < 0.02
    # C122 = D_d1 k2 = (1/r) d/dw [cos w / (R + r cos w)]; the others vanish
    c122 = -(R / r) * np.sin(w) / (R + r * np.cos(w)) ** 2
    u = np.arctan2(v[:, 1], v[:, 0])
    dw = np.stack([-np.sin(w) * np.cos(u), -np.sin(w) * np.sin(u), np.cos(w)], 1)
    sign = np.sign((c.d1 * dw).sum(1))
    assert np.abs(sign * c.dcurv[:, 2] - c122).max() < 0.02 * np.abs(c122).max()
    assert np.abs(c.dcurv[:, [0, 1, 3]]).max() < 0.01 * np.abs(c122).max()


def test_crease_split_normals_keep_flat_faces_flat():
    v, f = shapes.cylinder(1.0, 2.0, 48)
    mesh = shapes.as_mesh((v, f))
    split = mesh.corner_normals(mesh.crease_edges(30.0))
    c = vertex_curvatures(mesh, split)
    centre = np.abs(mesh.vertices[:, :2]).sum(1) < 1e-9  # the cap centres: flat
    assert np.abs(c.k1[centre]).max() < 1e-9
    smooth = vertex_curvatures(mesh)                     # averaged across the rim: bent
    assert np.abs(smooth.k1[~centre]).max() > 0.5


@pytest.mark.parametrize("smooth", [0.0, LINE_SMOOTH])
def test_sphere_has_no_ridges_or_valleys(smooth):
    mesh = shapes.as_mesh(shapes.icosphere(4, 1.5))
    c = vertex_curvatures(mesh, smooth=smooth)
    assert len(ridge_valley_segments(mesh, c, kind="ridge")) == 0
    assert len(ridge_valley_segments(mesh, c, kind="valley")) == 0


def grid(fn, n=81):
    x, y = np.meshgrid(np.linspace(-1, 1, n), np.linspace(-1, 1, n), indexing="ij")
    v = np.stack([x.ravel(), y.ravel(), fn(x, y).ravel()], 1)
    i, j = np.meshgrid(np.arange(n - 1), np.arange(n - 1), indexing="ij")
    a = (i * n + j).ravel()
    f = np.concatenate([np.stack([a, a + n, a + n + 1], 1), np.stack([a, a + n + 1, a + 1], 1)])
    return shapes.as_mesh((v, f))


def test_ridge_of_a_crest():
    """z = h exp(-x^2/s): k1 is largest on x = 0 along d1 = x, a ridge line along y; its flanks
    are concave, with valleys (minima of k2 across the crest) on both sides."""
    mesh = grid(lambda x, y: 0.2 * np.exp(-x * x / 0.1))
    c = vertex_curvatures(mesh)
    assert c.k1[np.abs(mesh.vertices[:, 0]) < 1e-9].min() > 3.5     # 2h/s = 4
    ridge = ridge_valley_segments(mesh, c, kind="ridge", threshold=2.0, scale=1.0, min_length=0.2)
    assert len(ridge) > 0 and np.all(ridge.kind == TYPE_CODE["ridge"])
    assert np.abs(ridge.p[..., 0]).max() < 0.02
    assert np.ptp(ridge.p[..., 1]) > 1.8                           # the whole crest
    from nprcli.lines.chains import chain_segments
    assert len(chain_segments(ridge)) == 1                          # one chain: shared edge keys
    valley = ridge_valley_segments(mesh, c, kind="valley", threshold=0.5, scale=1.0, min_length=0.2)
    assert len(valley) > 0 and np.all(np.abs(valley.p[..., 0]) > 0.2)


def test_nefertiti_curvature_is_finite():
    """A 2M-face scan's tensors are finite everywhere (its time is measured in make bench's
    ``curvature`` section, never here)."""
    from tests.support import MODELS

    path = MODELS / "nefertiti.obj"
    if not path.exists():
        raise FileNotFoundError(f"test model missing: {path}")
    from nprcli.mesh.load import load_objects
    from nprcli.mesh.mesh import Mesh
    mesh = Mesh.from_objects(load_objects(path))
    c = vertex_curvatures(mesh, mesh.corner_normals())
    assert np.isfinite(c.k1).all() and np.isfinite(c.dcurv).all()
