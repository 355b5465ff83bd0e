"""Randomized silhouette search (Markosian et al.) against the exhaustive mesh silhouette."""

from __future__ import annotations

import numpy as np
import pytest

from nprcli.camera import Camera, orbit_camera
from nprcli.lines.features import silhouette_edges
from nprcli.lines.silhouette_search import SilhouetteTracker, random_search, recall
from nprcli.mesh.shapes import as_mesh, icosphere, torus
from tests.support import MODELS


@pytest.fixture(scope="module")
def bunny():
    from nprcli.mesh.load import load_objects
    from nprcli.mesh.mesh import Mesh

    path = MODELS / "stanford-bunny.obj"
    if not path.exists():
        raise FileNotFoundError(f"test model missing: {path}")
    return Mesh.from_objects(load_objects(path))


def test_one_loop_found_from_one_edge():
    mesh = as_mesh(icosphere(4))
    cam = Camera([0.3, 0.2, 4.0], [0, 0, 0], [0, 1, 0], 500, 500)
    truth = silhouette_edges(mesh, cam)
    r = random_search(mesh, cam, fraction=0.01, seed=1)
    assert set(r.edges.tolist()) == set(truth.tolist())
    assert r.edges_tested < 0.2 * len(mesh.edges)


def test_torus_two_loops():
    mesh = as_mesh(torus(1.0, 0.4, 64, 32))
    cam = orbit_camera(mesh.vertices, 500, 500, view=(20, 40))
    truth = silhouette_edges(mesh, cam)
    r = random_search(mesh, cam, fraction=0.01, seed=0)
    assert recall(mesh, cam, r.edges, truth) == 1.0


def test_bunny_single_frame(bunny):
    cam = orbit_camera(bunny.vertices, 1000, 1000)
    truth = silhouette_edges(bunny, cam)
    n = len(bunny.edges)
    rows = []
    for f in (0.005, 0.01, 0.05):
        r = random_search(bunny, cam, fraction=f, seed=0)
        assert np.isin(r.edges, truth).all()            # never a false silhouette
        rows.append((f, recall(bunny, cam, r.edges, truth), r.edges_tested / n))
    print("\nbunny (fraction, recall, tested):", [tuple(round(x, 4) for x in row) for row in rows])
    # the long loops are found from any edge; the misses are loops of a few edges no sample hit
    f, rec, tested = rows[1]
    assert tested < 0.10 and rec > 0.9
    assert rows[2][1] > rows[0][1]
    # the grazing band beside the loops found holds small loops no sample hit
    plain = random_search(bunny, cam, fraction=0.01, seed=0, band=False)
    assert recall(bunny, cam, plain.edges, truth) < rec


def test_bunny_acceptance_over_seeds(bunny):
    """At the default fraction: at least 95 % of the exhaustive length on average over seeds,
    every run under 10 % of the edges tested."""
    cam = orbit_camera(bunny.vertices, 1000, 1000)
    truth = silhouette_edges(bunny, cam)
    runs = [random_search(bunny, cam, seed=s) for s in range(8)]
    recs = [recall(bunny, cam, r.edges, truth) for r in runs]
    tested = [r.edges_tested / len(bunny.edges) for r in runs]
    print(f"\nbunny, 8 seeds: recall mean {np.mean(recs):.4f} min {min(recs):.4f}; tested max {max(tested):.4f}")
    assert np.mean(recs) >= 0.95 and min(recs) > 0.92
    assert max(tested) < 0.10


def test_bunny_turntable_coherence(bunny):
    tracker = SilhouetteTracker(bunny, fraction=0.02, seed=0)
    n = len(bunny.edges)
    recs, tested = [], []
    for az in range(0, 360, 10):
        cam = orbit_camera(bunny.vertices, 1000, 1000, view=(az, 20))
        r = tracker.frame(cam)
        truth = silhouette_edges(bunny, cam)
        assert np.isin(r.edges, truth).all()
        recs.append(recall(bunny, cam, r.edges, truth))
        tested.append(r.edges_tested / n)
    print(f"\nturntable: recall mean {np.mean(recs):.4f} min {np.min(recs):.4f}; tested mean "
          f"{np.mean(tested[1:]):.4f} max {np.max(tested[1:]):.4f} (first {tested[0]:.4f})")
    assert max(tested[1:]) < 0.3                          # far fewer than exhaustive (1.0)
    assert np.mean(tested[1:]) < 0.2
    assert np.mean(recs[1:]) > 0.9 and min(recs) > 0.8
