"""Randomized silhouette search (Markosian et al.) against the exhaustive mesh silhouette."""

from __future__ import annotations

import numpy as np
import pytest

from nprcli.camera import Camera, orbit_camera
from nprcli.lines.features import silhouette_edges
from nprcli.lines.silhouette_search import SilhouetteTracker, coherent_search, random_search, recall
from nprcli.mesh.shapes import as_mesh, icosphere, torus
from nprcli.request import CameraSpec, RenderRequest, frame_cameras
from tests.support import MODELS


def _model(name):
    from nprcli.mesh.load import load_objects
    from nprcli.mesh.mesh import Mesh

    path = MODELS / name
    if not path.exists():
        raise FileNotFoundError(f"test model missing: {path}")
    return Mesh.from_objects(load_objects(path))


@pytest.fixture(scope="module")
def bunny():
    return _model("stanford-bunny.obj")


@pytest.fixture(scope="module")
def fertility():
    return _model("fertility.obj")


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
    # the long loops are followed from any edge; the misses are loops of a few edges the flood did
    # not reach. Each face the flood takes in is compared with its three neighbours, so it tests
    # more edges than turning half a fan at each silhouette vertex did, in less time.
    f, rec, tested = rows[1]
    assert tested < 0.15 and rec > 0.95
    assert rows[2][1] > rows[0][1]
    # the grazing band beside the loops found holds small loops no sample hit
    plain = random_search(bunny, cam, fraction=0.01, seed=0, band=False)
    assert recall(bunny, cam, plain.edges, truth) < rec


def test_bunny_acceptance_over_seeds(bunny):
    """At the default fraction: at least 95 % of the exhaustive length in every run over seeds,
    every run under 15 % of the edges tested."""
    cam = orbit_camera(bunny.vertices, 1000, 1000)
    truth = silhouette_edges(bunny, cam)
    runs = [random_search(bunny, cam, seed=s) for s in range(8)]
    recs = [recall(bunny, cam, r.edges, truth) for r in runs]
    tested = [r.edges_tested / len(bunny.edges) for r in runs]
    print(f"\nbunny, 8 seeds: recall mean {np.mean(recs):.4f} min {min(recs):.4f}; tested max {max(tested):.4f}")
    assert min(recs) >= 0.95
    assert max(tested) < 0.15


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
    assert min(recs) >= 0.95


def _turntable(mesh, frames=12):
    """The cameras of `npr render --frames 12 --orbit`."""
    return frame_cameras(RenderRequest("", [], camera=CameraSpec(), frames=frames), mesh, 1024, 1024, 0.05)


@pytest.mark.parametrize("name", ["bunny", "fertility"])
def test_turntable_recall_every_frame(name, request):
    """12 frames, 30 degrees apart, seeded frame to frame: every frame finds at least 95 % of the
    exhaustive silhouette edges, by count and by image length, and no edge that is not one."""
    mesh = request.getfixturevalue(name)
    tracker = SilhouetteTracker(mesh)
    for cam in _turntable(mesh):
        truth = silhouette_edges(mesh, cam)
        r = tracker.frame(cam)
        assert np.isin(r.edges, truth).all()
        assert np.isin(truth, r.edges).mean() >= 0.95
        assert recall(mesh, cam, r.edges, truth) >= 0.95
        assert 0 < r.faces_evaluated < len(mesh.faces) and r.edges_tested < len(mesh.edges)


def test_frame_work_does_not_grow_with_the_mesh(bunny):
    """A seeded frame without a sample does the same work with a flat sheet of 80,000 faces
    beside the model (it faces the camera: no silhouette, no band), and finds the same edges."""
    n = 200
    x, y = np.meshgrid(np.linspace(-3, 3, n + 1), np.linspace(-3, 3, n + 1), indexing="ij")
    lo, hi = bunny.bounds
    v = np.stack([x.ravel(), y.ravel(), np.full(x.size, lo[2] - 0.5 * (hi - lo)[2])], axis=1)
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    a = (i * (n + 1) + j).ravel()
    sheet = np.concatenate([np.stack([a, a + n + 1, a + n + 2], 1), np.stack([a, a + n + 2, a + 1], 1)])
    both = as_mesh((bunny.vertices, bunny.faces), (v, sheet))
    assert len(both.faces) == len(bunny.faces) + 80000
    eye = 0.5 * (lo + hi) + np.array([0.0, 0.0, 3.0]) * np.linalg.norm(hi - lo)
    before = Camera(eye + [0.02, 0.0, 0.0], 0.5 * (lo + hi), [0, 1, 0], 800, 800, 30.0)
    cam = Camera(eye, 0.5 * (lo + hi), [0, 1, 0], 800, 800, 30.0)
    runs = []
    for mesh in (bunny, both):
        previous = silhouette_edges(mesh, before)
        r = coherent_search(mesh, cam, previous, fraction=0.0)
        runs.append((r.faces_evaluated, r.edges_tested, {tuple(e) for e in mesh.edges[r.edges].tolist()}))
        assert np.isin(r.edges, silhouette_edges(mesh, cam)).all()
    assert runs[0] == runs[1]


def test_stamps_carry_no_state_between_frames(bunny):
    """The stamps that mark what a frame evaluated are never cleared: the same view twice finds
    everything the first search found (all of it is still a silhouette, so it seeds the second)
    and counts its own tests only."""
    cam = orbit_camera(bunny.vertices, 1000, 1000, view=(80, 10))
    tracker = SilhouetteTracker(bunny, seed=3)
    first = tracker.frame(cam)
    second = tracker.frame(cam)
    assert set(first.edges.tolist()) <= set(second.edges.tolist())
    assert np.isin(second.edges, silhouette_edges(bunny, cam)).all()
    assert second.edges_tested < 0.3 * len(bunny.edges)


def test_pipeline_carries_the_tracker_and_skips_it_for_crease_silhouettes(bunny):
    """In a frame sequence the pipeline hands its tracker to the next frame (frame-to-frame
    seeding); with silhouettes automatic only those along creases are needed, which are tested
    directly: no search runs."""
    from nprcli.pipeline import Features, Pipeline
    from nprcli.stats import Stats

    cams = _turntable(bunny, 4)
    feats = Features(("silhouette", "boundary", "crease"), silhouette=True, refine_tolerance=None,
                     silhouette_search="random")
    tracker, drawn = None, []
    for cam in cams[:2]:
        p = Pipeline(bunny, cam, feats, Stats(), tracker=tracker)
        assert len(p.edge_features) > 0
        assert tracker is None or p.tracker is tracker
        tracker = p.tracker
        drawn.append(p.stats.counts["faces_evaluated"])
    assert len(tracker.history) == 2 and max(drawn) < 0.5 * len(bunny.faces)
    auto = Pipeline(bunny, cams[0], Features(refine_tolerance=None, silhouette_search="random"), Stats())
    _ = auto.edge_features
    assert auto.tracker is None and "edges_tested" not in auto.stats.counts


def test_auto_searches_only_big_smooth_meshes(monkeypatch):
    """auto: the search where its band is a few percent of a big mesh, else every edge; the
    exhaustive frames give exactly the exhaustive test's edges."""
    from nprcli.lines import silhouette_search as ss
    from nprcli.lines.features import silhouette_edges
    from nprcli.mesh.load import load_objects
    from nprcli.mesh.mesh import Mesh

    smooth = as_mesh(icosphere(5, 1.0))                      # 20k faces, every dihedral tiny
    rough = Mesh.from_objects(load_objects(MODELS / "stanford-bunny.obj"))
    assert ss.expected_band_share(smooth) < 0.05 < ss.expected_band_share(rough)
    assert not ss.search_pays(smooth)                        # too small
    monkeypatch.setattr(ss, "SEARCH_MIN_FACES", 10_000)
    assert ss.search_pays(smooth) and not ss.search_pays(rough)
    for mesh, exhaustive in ((smooth, False), (rough, True)):
        tracker = ss.SilhouetteTracker(mesh, auto=True)
        assert tracker.exhaustive == exhaustive
        for view in ((30.0, 20.0), (60.0, 20.0)):
            cam = orbit_camera(mesh.vertices, 400, 400, view=view)
            r = tracker.frame(cam)
            if exhaustive:
                assert np.array_equal(r.edges, silhouette_edges(mesh, cam))
                assert r.faces_evaluated == len(mesh.faces)
            else:
                assert r.faces_evaluated < len(mesh.faces) / 2
                assert ss.recall(mesh, cam, r.edges, silhouette_edges(mesh, cam)) > 0.95


def test_cli_auto_says_what_it_ran(tmp_path):
    """`--silhouette-search auto` on the bunny (small, rough: exhaustive) gives the exhaustive
    drawing, and --stats says which search ran."""
    import json

    from tests.support import npr
    style = tmp_path / "mesh-silhouettes.yaml"
    style.write_text("features:\n  silhouette: true\n")
    outs = {}
    for mode in ("exhaustive", "auto", "random"):
        out, stats = tmp_path / f"{mode}.svg", tmp_path / f"{mode}.json"
        npr("render", MODELS / "stanford-bunny.obj", "--style", style, "--silhouette-search", mode,
            "-o", out, "--stats", stats, check=True)
        outs[mode] = (out.read_bytes(), json.loads(stats.read_text())["counts"])
    assert outs["auto"][0] == outs["exhaustive"][0]
    assert outs["auto"][1].get("silhouette_search_exhaustive") == 1
    assert outs["random"][1].get("silhouette_search_random") == 1
