"""The Embree scene: the fast buffer upload and embreex's own TriangleMesh give the same hits."""

import numpy as np

from nprcli.mesh.shapes import as_mesh, icosphere
from nprcli.visibility import raycast


def _hits(caster, n=2000):
    rng = np.random.default_rng(3)
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    o = caster.to_local(-3.0 * d + rng.normal(scale=0.2, size=(n, 3)))
    return caster.first_hit(o, d, np.full(n, 10.0 * caster.scale))


def test_fast_upload_matches_embreex_triangle_mesh(monkeypatch):
    mesh = as_mesh(icosphere(3), icosphere(2, 0.5, (1.2, 0.0, 0.0)))
    fast = raycast.RayCaster(mesh)
    t_fast, f_fast = _hits(fast)
    monkeypatch.setattr(raycast, "upload_triangles", lambda *a, **k: False)
    slow = raycast.RayCaster(mesh)
    t_slow, f_slow = _hits(slow)
    assert (f_fast >= 0).mean() > 0.5
    assert np.array_equal(f_fast, f_slow)
    assert np.allclose(t_fast, t_slow, atol=1e-6)
