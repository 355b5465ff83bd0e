"""`make bench` section turntable: exhaustive against randomized silhouette search (Markosian et
al., seeded frame to frame) on 12-frame turntables, mesh silhouettes drawn.

Per scene: the search stage alone on all 12 frames (the exhaustive test and the tracker
alternating frame by frame), its recall against the exhaustive edges (count and image length,
per frame), the share of edges tested and of faces whose facing was computed; then the whole
per-frame pipeline (search, edge segments, chaining, split, ray-cast visibility, strokes) for
the first frames in both modes, alternating, with the stage that dominates. Wall times on this
machine, medians; nothing here fails on timing.
"""

from __future__ import annotations

import statistics
import time
from functools import lru_cache

import numpy as np

TYPES = ("silhouette", "boundary", "crease")   # mesh silhouettes drawn (style features.silhouette: true)
FRAMES = 12
PIPELINE_FRAMES = 3                             # whole frames run per mode; the first is not timed


@lru_cache(maxsize=4)
def mesh_of(path):
    """The cleaned mesh of a model file, loaded once for the sections that share it."""
    from nprcli.mesh.load import load_objects
    from nprcli.mesh.mesh import Mesh
    return Mesh.from_objects(load_objects(path))


def cameras(mesh, fov: float, frames: int = FRAMES, size: int = 1024):
    """The cameras of `npr render --frames N --orbit --fov F` (azimuth 35 + 360 k / N, elevation
    20, one distance for the whole turn)."""
    from nprcli.request import CameraSpec, RenderRequest, frame_cameras
    req = RenderRequest("", [], camera=CameraSpec(view=(35.0, 20.0), fov=fov), frames=frames)
    return frame_cameras(req, mesh, size, size, 0.05)


def search_frames(mesh, cams, fraction: float) -> dict:
    """Search stage per frame, exhaustive and random alternating; recall per frame."""
    from nprcli.lines.features import silhouette_edges
    from nprcli.lines.silhouette_search import SilhouetteTracker, edge_image_length

    t0 = time.perf_counter()
    tracker = SilhouetteTracker(mesh, fraction)
    init = time.perf_counter() - t0
    rows = []
    for cam in cams:
        mesh.view_memo.face_front = None              # a new view: nothing cached from the last
        t0 = time.perf_counter()
        truth = silhouette_edges(mesh, cam)
        t_exh = time.perf_counter() - t0
        t0 = time.perf_counter()
        r = tracker.frame(cam)
        t_rnd = time.perf_counter() - t0
        hit = np.isin(truth, r.edges, assume_unique=True)
        total = edge_image_length(mesh, cam, truth)
        rows.append(dict(exh=t_exh, rnd=t_rnd, n=float(hit.mean()) if len(truth) else 1.0,
                         length=edge_image_length(mesh, cam, truth[hit]) / total if total else 1.0,
                         tested=r.edges_tested / len(mesh.edges), faces=r.faces_evaluated / len(mesh.faces),
                         sil=len(truth) / len(mesh.edges)))
    return dict(init=init, rows=rows)


def unseeded_frames(mesh, cams, fraction: float) -> list[float]:
    """Length recall of a fresh random search every frame (no frame-to-frame seeding), same
    per-mesh arrays: what the seeding adds."""
    from nprcli.lines.features import silhouette_edges
    from nprcli.lines.silhouette_search import SearchMesh, _search_frame, _Stamps, recall

    sm = SearchMesh(mesh)
    st = _Stamps(sm)
    rng = np.random.default_rng(0)
    out = []
    for cam in cams:
        r = _search_frame(sm, st, cam, None, fraction, rng, True)
        out.append(recall(mesh, cam, r.edges, silhouette_edges(mesh, cam)))
    return out


def pipeline_frames(mesh, cams, fraction: float, frames: int = PIPELINE_FRAMES) -> dict:
    """Whole per-frame pipeline up to strokes, both modes alternating frame by frame, sharing
    one BVH and the view-independent caches; the tracker carried across frames as `npr render`
    does. The first frame (where the tracker makes its per-mesh arrays) is left out."""
    from nprcli.pipeline import Features, Pipeline
    from nprcli.stats import Stats
    from nprcli.visibility.raycast import RayCaster

    caster = RayCaster(mesh)
    state = {m: dict(tracker=None, total=[], search=[], stages={}) for m in ("exhaustive", "random")}
    for k, cam in enumerate(cams[:frames]):
        for mode, s in state.items():
            st = Stats()
            feats = Features(TYPES, silhouette=True, refine_tolerance=None, silhouette_search=mode,
                             fraction=fraction)
            p = Pipeline(mesh, cam, feats, st, caster, tracker=s["tracker"])
            mesh.view_memo.face_front = None
            t0 = time.perf_counter()
            _ = p.strokes
            elapsed = time.perf_counter() - t0
            s["tracker"] = p.tracker
            if k == 0:
                continue
            s["total"].append(elapsed)
            s["search"].append(st.stages.get("silhouettes", 0.0))
            for name, v in st.stages.items():
                s["stages"][name] = s["stages"].get(name, 0.0) + v
    return state


def _med(x) -> float:
    return statistics.median(x) if len(x) else float("nan")


def run(models, quick: bool = False) -> None:
    from bench import scenes
    from nprcli.lines.silhouette_search import DEFAULT_FRACTION, expected_band_share, search_pays

    print(f"## Silhouette search on {FRAMES}-frame turntables: exhaustive vs random (Markosian, seeded frame to "
          "frame), mesh silhouettes")
    paths = scenes.build(models)
    todo = [("bunnies36 (PLY)", paths["bunnies36.ply"], 39.5978, 3),
            ("stanford-bunny", models / "stanford-bunny.obj", 30.0, 5),
            ("fertility", models / "fertility.obj", 30.0, 0)]
    if not quick:
        todo.insert(1, ("fertility x4 (smooth)", paths["fertility4.obj"], 30.0, 0))
    frac = DEFAULT_FRACTION
    print(f"(fraction {frac}: sampled each frame beside the previous frame's silhouette; wall s per frame, "
          "medians over frames 1-11; recall = found / exhaustive silhouette edges, min over the 12 frames)")
    head = (f"{'scene':22s} {'faces':>8s} {'sil %E':>6s} {'exh s':>7s} {'rnd s':>7s} {'ratio':>6s} "
            f"{'1st rnd':>7s} {'init':>6s} {'recall n':>8s} {'len':>6s} {'unseeded':>8s} {'tested':>6s} {'faces':>6s} "
            f"{'band':>6s} auto")
    print(head)
    whole = []
    for label, path, fov, frames in todo:
        mesh = mesh_of(path)
        cams = cameras(mesh, fov)
        s = search_frames(mesh, cams, frac)
        rows = s["rows"]
        exh = _med([r["exh"] for r in rows[1:]])
        rnd = _med([r["rnd"] for r in rows[1:]])
        unseeded = min(unseeded_frames(mesh, cams, frac))
        print(f"{label:22s} {len(mesh.faces):8d} {100 * _med([r['sil'] for r in rows]):6.2f} {exh:7.4f} "
              f"{rnd:7.4f} {rnd / exh:5.2f}x {rows[0]['rnd']:7.4f} {s['init']:6.2f} "
              f"{min(r['n'] for r in rows):8.4f} {min(r['length'] for r in rows):6.4f} {unseeded:8.4f} "
              f"{100 * _med([r['tested'] for r in rows[1:]]):5.1f}% {100 * _med([r['faces'] for r in rows[1:]]):5.1f}% "
              f"{100 * expected_band_share(mesh):5.1f}% {'random' if search_pays(mesh) else 'exhaustive'}",
              flush=True)
        if frames:
            whole.append((label, pipeline_frames(mesh, cams, frac, 2 if quick else frames)))
    print("(ratio = random / exhaustive search stage; 1st rnd: the first frame, sampled only; init: the per-mesh "
          "arrays, once; unseeded: min length recall of a fresh search every frame; tested / faces: edges tested and "
          "faces whose facing was computed, share of the mesh, median frame; band: the faces a search must look at "
          "for a view at random, expected from the mesh alone; auto: what --silhouette-search auto runs, chosen from "
          "the size and the band)")
    print()
    print("Whole frame (pipeline to strokes: search, edge segments, chains, split, ray-cast visibility), frames "
          "after the first, modes alternating; wall s per frame (median)")
    print(f"{'scene':22s} {'mode':10s} {'frame s':>8s} {'search s':>8s} {'share':>6s} {'rest s':>7s}  top stages "
          "(summed)")
    for label, state in whole:
        for mode, s in state.items():
            t, srch = _med(s["total"]), _med(s["search"])
            top = sorted(s["stages"].items(), key=lambda kv: -kv[1])[:4]
            rest = _med([a - b for a, b in zip(s["total"], s["search"])])
            print(f"{label:22s} {mode:10s} {t:8.3f} {srch:8.4f} {100 * srch / t:5.1f}% {rest:7.3f}  "
                  + ", ".join(f"{k} {v:.2f}" for k, v in top))
        ex, rn = _med(state["exhaustive"]["total"]), _med(state["random"]["total"])
        print(f"{'':22s} {'random/exh':10s} {rn / ex:7.2f}x")
    print(EXPLAIN_SEARCH)
    print()


EXPLAIN_SEARCH = """\
(The exhaustive test is one vectorized pass over the mesh: a dot product per face, a sign comparison per edge,
as cheap per element as numpy gets. The random search does less: a sample, the previous frame's edges, then a
flood along the loops and through the band of faces that can hold a silhouette edge (|cos| under the chord to
their neighbours' normals), so its work follows the silhouette, not the mesh (the faces column). But each face it
touches costs several times what the streaming pass pays, and each flood round a fixed numpy overhead. So it wins
where the silhouette and its band are a small part of a big mesh (the smooth fertility x4: a few percent of the
faces) and loses where they are not: on the scanned bunnies about 3 % of all edges are silhouette edges, most in
small loops of scan noise along every outline, and finding 95 % of them touches about a quarter of the faces; on
small meshes the rounds' overhead dominates. Thirty degrees apart, frames share few silhouette edges: the seeding
adds little over a fresh sample (unseeded). The search is a few percent of a whole frame in either mode: the
split at crossings and visibility dominate both alike.)"""
