"""Cheaper visibility (z-buffer, Appel's QI propagation) against the exact one-ray-per-segment QI."""

from __future__ import annotations

import numpy as np
import pytest

from nprcli.bench.scenes import two_sphere_scene
from nprcli.pipeline import Features, Pipeline
from nprcli.visibility.fast import appel_qi, mislabelled_fraction, segment_lengths, zbuffer_qi
from tests.support import MODELS


@pytest.fixture(scope="module")
def two_spheres():
    mesh, cam = two_sphere_scene(3)
    p = Pipeline(mesh, cam, Features(types=("contour",), hidden_needed=True, crease_angle=90.0))
    return p, p.visibility.primary.copy()


@pytest.fixture(scope="module")
def bunny():
    from nprcli.camera import orbit_camera
    from nprcli.mesh.load import load_objects
    from nprcli.mesh.mesh import Mesh

    path = MODELS / "stanford-bunny.obj"
    if not path.exists():
        raise FileNotFoundError(f"test model missing: {path}")
    mesh = Mesh.from_objects(load_objects(path))
    cam = orbit_camera(mesh.vertices, 1000, 1000)
    p = Pipeline(mesh, cam, Features(types=("contour", "boundary", "crease"), hidden_needed=True))
    return p, p.visibility.primary.copy()


def test_appel_two_spheres_exact(two_spheres):
    p, ref = two_spheres
    r = appel_qi(p)
    assert r.qi.shape == ref.shape and r.qi.dtype == np.int32
    assert (ref > 0).any() and (ref == 2).any()      # A's contour behind B: both of B's sheets
    assert mislabelled_fraction(p, r.qi, ref, hidden_only=False) == 0.0
    assert r.rays < p.stats.counts["rays_visibility"]
    assert r.corrections == 0


def test_appel_bunny(bunny):
    p, ref = bunny
    r = appel_qi(p, verify_every=16)
    exact_rays = p.stats.counts["rays_visibility"]
    print(f"\nappel bunny: rays {r.rays} vs {exact_rays}, forced {r.forced}, events {r.events}, "
          f"mislabelled {mislabelled_fraction(p, r.qi, ref):.4f}, "
          f"QI differs {mislabelled_fraction(p, r.qi, ref, False):.4f}")
    assert r.rays < 0.5 * exact_rays                 # saves over half the rays
    assert mislabelled_fraction(p, r.qi, ref) < 0.01
    assert mislabelled_fraction(p, r.qi, ref, hidden_only=False) < 0.03


def test_appel_verification_rays_count(bunny):
    p, ref = bunny
    # a ray on every segment outside cusp runs: no propagation errors left there
    every = appel_qi(p, verify_every=1)
    default = appel_qi(p)
    assert every.rays > default.rays and every.detail["verify"] > 0
    assert every.corrections > 0                     # the verification rays caught some
    assert mislabelled_fraction(p, every.qi, ref, False) < mislabelled_fraction(p, default.qi, ref, False)
    none = appel_qi(p, verify_every=0)
    assert none.rays <= appel_qi(p, verify_every=4).rays


def _qi_disagreement(a, qa, b, qb) -> float:
    """Chain-parameter length where two segmentations (chain, u0, u1) disagree on visibility,
    as a fraction of the total."""
    bad = total = 0.0
    for ch in np.union1d(a.chain, b.chain):
        ma, mb = a.chain == ch, b.chain == ch
        cuts = np.union1d(np.r_[a.u0[ma], a.u1[ma]], np.r_[b.u0[mb], b.u1[mb]])
        mid = 0.5 * (cuts[1:] + cuts[:-1])
        ia = np.searchsorted(a.u1[ma], mid)
        ib = np.searchsorted(b.u1[mb], mid)
        ok = (ia < ma.sum()) & (ib < mb.sum())
        w = np.diff(cuts)[ok]
        total += w.sum()
        bad += w[(qa[ma][ia[ok]] > 0) != (qb[mb][ib[ok]] > 0)].sum()
    return bad / total


def test_appel_refine_moves_transitions(bunny):
    """The refined transitions land where the exact pipeline's bisection puts them: the
    segments agree but for slivers (a transition by a closed chain's start may land on
    either side of it)."""
    p, ref = bunny
    r = appel_qi(p, refine=True)
    exact = p.visibility
    assert abs(len(r.elementary.chain) - len(exact.qi)) <= 0.01 * len(exact.qi)
    assert (r.elementary.u0 <= r.elementary.u1 + 1e-12).all()
    assert _qi_disagreement(exact.elementary, exact.qi, r.elementary, r.qi) < 0.01


@pytest.mark.parametrize("scene", ["two_spheres", "bunny"])
def test_zbuffer(scene, request):
    p, ref = request.getfixturevalue(scene)
    r = zbuffer_qi(p)
    assert r.qi.shape == ref.shape and r.rays == 0
    err = mislabelled_fraction(p, r.qi, ref)
    print(f"\nzbuffer {scene}: mislabelled {err:.4f}")
    assert err < (0.001 if scene == "two_spheres" else 0.05)
    # a contour point sits on the silhouette: the nearest depth in the window or the pixel
    # under it sees the surface just inside, and wrongly hides visible contours
    assert mislabelled_fraction(p, zbuffer_qi(p, sample="min").qi, ref) > 2 * err + 0.01
    assert mislabelled_fraction(p, zbuffer_qi(p, sample="pixel", tol=1e-3).qi, ref) > 2 * err + 0.01


def test_segment_lengths(two_spheres):
    p, _ = two_spheres
    total = segment_lengths(p.projected, p.elementary).sum()
    xy = p.projected.xy
    assert total == pytest.approx(np.hypot(*np.diff(xy, axis=0).T)[
        np.concatenate([np.arange(a, b - 1) for a, b in zip(p.projected.lines.offsets[:-1],
                                                           p.projected.lines.offsets[1:])])].sum(), rel=1e-9)
