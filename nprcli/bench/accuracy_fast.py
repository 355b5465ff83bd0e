"""Extra ``npr bench accuracy`` knobs: image-space vs object-space contours, cheaper
visibility (z-buffer, Appel) vs one ray per segment, randomized silhouette search."""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np

from nprcli.bench.scenes import Row, _time, hausdorff, two_sphere_scene
from nprcli.camera import Camera, orbit_camera
from nprcli.mesh.shapes import as_mesh, icosphere
from nprcli.pipeline import Features, Pipeline

# the bunny scan from the shared test models (beside the checkout, or $NPR_MODELS)
_MODELS = os.environ.get("NPR_MODELS") or Path(__file__).resolve().parents[3] / "shared" / "models"
BUNNY = str(Path(_MODELS) / "stanford-bunny.obj")


def _sphere(size: int):
    cam = Camera([0.0, 0.0, 4.0], [0, 0, 0], [0, 1, 0], size, size, 30.0)
    r = 0.5 * size * np.tan(np.arcsin(0.25)) / np.tan(np.radians(15))
    t = np.linspace(0, 2 * np.pi, 4000, endpoint=False)
    return cam, [np.stack([size / 2 + r * np.cos(t), size / 2 + r * np.sin(t)], 1)]


def image_edges_knob(quick: bool) -> list[Row]:
    """Sphere contour: image-space edges (G-buffer, per mode) vs the interpolated object-space
    contour, at several resolutions. Error: Hausdorff px to the analytic circle."""
    from nprcli.lines.image_edges import image_edge_polylines

    rows = []
    mesh = as_mesh(icosphere(5))
    for size in ((250, 500) if quick else (250, 500, 1000, 2000)):
        cam, truth = _sphere(size)
        feats = Features(types=("contour",), crease_angle=90.0)

        def obj():
            p = Pipeline(mesh, cam, feats)
            xy, _ = cam.project(p.chains.points)
            return [xy[a:b] for a, b in zip(p.chains.offsets[:-1], p.chains.offsets[1:])]
        secs, lines = _time(obj, 1)
        rows.append(Row("image_edges", f"object-interpolated@{size}px", hausdorff(lines, truth),
                        "px_hausdorff", secs, "sphere"))
        gb_secs, gb = _time(lambda: Pipeline(mesh, cam, feats).gbuffer, 1)
        for mode in ("depth", "normal", "combined"):
            secs, (_, lines) = _time(lambda: image_edge_polylines(gb, mode), 1)
            err = hausdorff(lines, truth) if lines else float("inf")
            rows.append(Row("image_edges", f"image-{mode}@{size}px", err, "px_hausdorff", secs + gb_secs,
                            "sphere", rays=size * size))
    return rows


def _bunny_pipe(size=1000):
    from nprcli.mesh.load import load_objects
    from nprcli.mesh.mesh import Mesh

    mesh = Mesh.from_objects(load_objects(BUNNY))
    cam = orbit_camera(mesh.vertices, size, size)
    return Pipeline(mesh, cam, Features(types=("contour", "boundary", "crease"), hidden_needed=True))


def visibility_fast_knob(quick: bool) -> list[Row]:
    """One ray per elementary segment (reference) vs z-buffer vs Appel's propagation.
    Error: image-length fraction labelled visible/hidden differently from the rays."""
    from nprcli.visibility.fast import appel_qi, mislabelled_fraction, zbuffer_qi

    rows = []
    mesh, cam = two_sphere_scene(3)
    scenes = [("two spheres", lambda: Pipeline(mesh, cam, Features(types=("contour",), hidden_needed=True,
                                                                   crease_angle=90.0)))]
    scenes.append(("bunny", _bunny_pipe))
    for name, make in scenes:
        p = make()
        _ = p.elementary  # made before the clock starts
        t0 = time.perf_counter()
        ref = p.visibility.primary  # one ray per elementary segment: what the cheap methods replace
        secs = time.perf_counter() - t0
        rays = p.stats.counts.get("rays_visibility", 0)  # primary QI casts, as appel counts them
        rows.append(Row("visibility_fast", "rays", 0.0, "mislabelled_length_fraction", secs, name, rays=rays))
        gb_secs, _ = _time(lambda: p.gbuffer, 1)
        for sample in ("max", "pixel"):
            z = zbuffer_qi(p, sample=sample)
            rows.append(Row("visibility_fast", f"zbuffer-{sample}", mislabelled_fraction(p, z.qi, ref),
                            "mislabelled_length_fraction", z.seconds + gb_secs, name, rays=z.gbuffer_rays))
        for k in ((16,) if quick else (0, 4, 16, 64)):
            a = appel_qi(p, verify_every=k)
            rows.append(Row("visibility_fast", f"appel-verify{k}", mislabelled_fraction(p, a.qi, ref),
                            "mislabelled_length_fraction", a.seconds, name, rays=a.rays))
    return rows


def silhouette_search_knob(quick: bool) -> list[Row]:
    """Randomized silhouette search on the bunny: missed image-length fraction of the
    exhaustive mesh silhouette against the sampled fraction. length_ratio: fraction of edges
    tested; rays: edges tested."""
    from nprcli.lines.features import silhouette_edges
    from nprcli.lines.silhouette_search import SilhouetteTracker, random_search, recall
    from nprcli.mesh.load import load_objects
    from nprcli.mesh.mesh import Mesh

    rows = []
    mesh = Mesh.from_objects(load_objects(BUNNY))
    cam = orbit_camera(mesh.vertices, 1000, 1000)
    truth = silhouette_edges(mesh, cam)
    secs, _ = _time(lambda: silhouette_edges(mesh, cam), 3)
    rows.append(Row("silhouette_search", "exhaustive", 0.0, "missed_length_fraction", secs, "bunny", 1.0,
                    len(mesh.edges)))
    for f in ((0.005, 0.02) if quick else (0.002, 0.005, 0.01, 0.02, 0.05, 0.1)):
        secs, r = _time(lambda: random_search(mesh, cam, f, seed=0), 1)
        rows.append(Row("silhouette_search", f"random-{f}", 1 - recall(mesh, cam, r.edges, truth),
                        "missed_length_fraction", secs, "bunny", r.edges_tested / len(mesh.edges), r.edges_tested))
    tracker = SilhouetteTracker(mesh, 0.02)
    miss, tested, t0 = [], [], time.perf_counter()
    for az in range(0, 360, 10 if not quick else 30):
        c = orbit_camera(mesh.vertices, 1000, 1000, view=(az, 20))
        r = tracker.frame(c)
        miss.append(1 - recall(mesh, c, r.edges, silhouette_edges(mesh, c)))
        tested.append(r.edges_tested)
    n = len(tested)
    rows.append(Row("silhouette_search", f"coherent-0.02 ({n} frames)", float(np.mean(miss)),
                    "missed_length_fraction", (time.perf_counter() - t0) / n, "bunny turntable",
                    float(np.mean(tested[1:])) / len(mesh.edges), int(np.mean(tested[1:]))))
    return rows


FAST_KNOBS = {"image_edges": image_edges_knob, "visibility_fast": visibility_fast_knob,
              "silhouette_search": silhouette_search_knob}
