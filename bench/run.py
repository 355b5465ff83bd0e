"""`make bench`: end-to-end time, stage split, sweep vs brute force, ray throughput.

Timings are medians of repeated runs on this machine; nothing here fails on timing.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
MODELS = Path(os.environ.get("NPR_MODELS", ROOT.parent / "shared" / "models"))
NPR = str(Path(sys.executable).parent / "npr")


def timed_process(args: list[str], repeat: int = 5) -> tuple[float, dict]:
    """Median wall time of the whole `npr` process, and the stats of the last run."""
    times, stats = [], {}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(repeat):
            stats_path = Path(tmp) / "stats.json"
            t0 = time.perf_counter()
            subprocess.run([NPR, *args, "--stats", str(stats_path)], check=True)
            times.append(time.perf_counter() - t0)
            stats = json.loads(stats_path.read_text())
    return statistics.median(times), stats


def end_to_end() -> None:
    print("## End to end: stanford-bunny.obj -> SVG (1024x1024, default style, visibility on)")
    with tempfile.TemporaryDirectory() as tmp:
        t, stats = timed_process(["render", str(MODELS / "stanford-bunny.obj"), "-o", f"{tmp}/b.svg"])
    print(f"process time (median of 5): {t:.3f} s   target < 0.8 s   (Freestyle ~1.5 s)")
    total = sum(stats["stages"].values())
    print(f"{'stage':22s} {'seconds':>8s} {'share':>6s}")
    for k, v in stats["stages"].items():
        print(f"{k:22s} {v:8.4f} {100 * v / total:5.1f}%")
    print(f"{'(python + imports)':22s} {t - total:8.4f}")
    print("counts:", ", ".join(f"{k}={v}" for k, v in stats["counts"].items()))
    print()


def sweep_vs_brute() -> None:
    from nprcli.camera import orbit_camera
    from nprcli.mesh.load import load_objects
    from nprcli.mesh.mesh import Mesh
    from nprcli.pipeline import Pipeline
    from nprcli.visibility.sweep import find_intersections

    print("## Sweep-line vs brute-force all pairs (same projected feature segments)")
    print(f"{'model':18s} {'segments':>8s} {'hits':>6s} {'same':>5s} {'sweep s':>8s} {'brute s':>8s} {'ratio':>6s}")
    for name in ("suzanne.obj", "spot.obj", "stanford-bunny.obj", "fandisk.obj"):
        mesh = Mesh.from_objects(load_objects(MODELS / name))
        pipe = Pipeline(mesh, orbit_camera(mesh.vertices, 1024, 1024))
        proj = pipe.projected
        start, chain, local = proj.piece_arrays()
        a, b = proj.xy[start], proj.xy[start + 1]
        res = {}
        for brute in (False, True):
            best = float("inf")
            for _ in range(3):
                t0 = time.perf_counter()
                out = find_intersections(a, b, 1e-6, brute_force=brute)
                best = min(best, time.perf_counter() - t0)
            res[brute] = (best, out)
        same = all(np.array_equal(x, y) for x, y in zip(res[False][1], res[True][1]))
        ts, tb = res[False][0], res[True][0]
        print(f"{name:18s} {len(a):8d} {len(res[False][1][0]):6d} {str(same):>5s} {ts:8.4f} {tb:8.4f} {tb / ts:6.1f}x")
    print()


def ray_throughput() -> None:
    from nprcli.camera import orbit_camera
    from nprcli.mesh.load import load_objects
    from nprcli.mesh.mesh import Mesh
    from nprcli.visibility.raycast import RayCaster

    print("## Embree ray throughput (bunny, rays from the eye toward random surface points)")
    mesh = Mesh.from_objects(load_objects(MODELS / "stanford-bunny.obj"))
    cam = orbit_camera(mesh.vertices, 1024, 1024)
    caster = RayCaster(mesh)
    rng = np.random.default_rng(0)
    n = 200_000
    f = rng.integers(0, len(mesh.faces), n)
    w = rng.dirichlet([1, 1, 1], n)
    pts = np.einsum("ij,ijk->ik", w, mesh.vertices[mesh.faces[f]])
    org, d, dist = cam.ray_origins(pts, 1.0)
    o = caster.to_local(org)
    t0 = time.perf_counter()
    caster.first_hit(o, d, dist * caster.scale)
    t1 = time.perf_counter()
    ex = np.concatenate([mesh.faces[f], np.full((n, 0), -1)], axis=1)
    caster.count_occluders(pts, ex, cam)
    t2 = time.perf_counter()
    print(f"first-hit rays: {n / (t1 - t0) / 1e6:.2f} M rays/s; full QI (re-cast past hits): "
          f"{n / (t2 - t1) / 1e6:.2f} M points/s")
    print()


SCALE_SCRIPT = r"""
import json, resource, sys, time
import numpy as np
t0 = time.perf_counter()
from nprcli.mesh.mesh import Mesh
from nprcli.mesh.load import RawObject, load_objects
from nprcli.stats import Stats
from nprcli.request import RenderRequest, render
name, copies, spacing, lines, out = sys.argv[1], int(sys.argv[2]), float(sys.argv[3]), sys.argv[4], sys.argv[5]
stats = Stats()
with stats.stage("load"):
    base = load_objects(name)[0]
    ext = base.vertices.max(0) - base.vertices.min(0)
    side = int(round(copies ** 0.5))
    objs = [RawObject(f"c{i}", base.vertices + np.array([(i % side) * ext[0] * 1.1 * spacing, 0,
                                                           (i // side) * ext[2] * 1.3 * spacing]),
                      base.faces) for i in range(copies)]
    mesh = Mesh.from_objects(objs)
render(RenderRequest(name, [(out, "svg")], lines=lines.split(",") if lines else None), stats, mesh)
d = stats.as_dict()
d["process_seconds"] = time.perf_counter() - t0
d["peak_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps(d))
"""

SCENES = [  # label, model, copies, spacing (1 = apart, < 1 = passing through each other), line types
    ("bunny", "stanford-bunny.obj", 1, 1.0, ""),
    ("nefertiti", "nefertiti.obj", 1, 1.0, ""),
    ("36 bunnies", "stanford-bunny.obj", 36, 1.0, ""),
    ("36 bunnies + intersections", "stanford-bunny.obj", 36, 1.0, "contour,boundary,crease,intersection"),
    ("36 bunnies overlapping + int.", "stanford-bunny.obj", 36, 0.6, "contour,boundary,crease,intersection"),
]


def scale(repeat: int = 3) -> None:
    print("## Scale: whole render to SVG (1024x1024, default style), scene built in one process")
    print(f"(best and median of {repeat} runs: this VM's speed drifts by 30% between runs)")
    print(f"{'scene':32s} {'faces':>9s} {'best s':>7s} {'median':>7s} {'peak MB':>8s}  top stages (best run)")
    with tempfile.TemporaryDirectory() as tmp:
        for label, name, copies, spacing, lines in SCENES:
            runs = []
            for _ in range(repeat):
                r = subprocess.run([sys.executable, "-c", SCALE_SCRIPT, str(MODELS / name), str(copies), str(spacing),
                                    lines, f"{tmp}/o.svg"], capture_output=True, text=True, check=True)
                runs.append(json.loads(r.stdout.strip().splitlines()[-1]))
            best = min(runs, key=lambda d: d["process_seconds"])
            med = statistics.median(d["process_seconds"] for d in runs)
            top = sorted(best["stages"].items(), key=lambda kv: -kv[1])[:5]
            print(f"{label:32s} {best['counts']['faces']:9d} {best['process_seconds']:7.2f} {med:7.2f} "
                  f"{max(d['peak_mb'] for d in runs):8.0f}  " + ", ".join(f"{k} {v:.2f}" for k, v in top))
        big = Path(tmp) / "bunnies36.obj"
        _write_copies(MODELS / "stanford-bunny.obj", 36, big)
        t, st = timed_process(["render", str(big), "-o", f"{tmp}/b.svg"], repeat=repeat)
        print(f"{'36 bunnies from a 96 MB OBJ':32s} {st['counts']['faces']:9d} {'':7s} {t:7.2f} {'':8s}  "
              f"whole npr process; load {st['stages']['load']:.2f}")
    print("(targets, 36 bunnies = 2.5M faces: < 2.5 s and < 2 GB; with intersection lines < 5 s, half of"
          " Line Art's 10 s; Line Art ~2.7 s without them, Freestyle ~14 s)")
    print()


def _write_copies(model: Path, copies: int, dest: Path) -> None:
    """An OBJ of ``copies`` side-by-side copies of ``model``, one ``o`` object each."""
    sys.path.insert(0, str(ROOT))
    from nprcli.mesh.load import load_objects
    base = load_objects(model)[0]
    ext = base.vertices.max(0) - base.vertices.min(0)
    side = int(round(copies ** 0.5))
    offset = 1
    with open(dest, "w") as fh:
        for i in range(copies):
            fh.write(f"o copy{i}\n")
            np.savetxt(fh, base.vertices + np.array([(i % side) * ext[0] * 1.1, 0, (i // side) * ext[2] * 1.3]),
                       fmt="v %.6f %.6f %.6f")
            np.savetxt(fh, base.faces + offset, fmt="f %d %d %d")
            offset += len(base.vertices)


def line_types() -> None:
    print("## Curvature lines on nefertiti (100k faces, 1024x1024, whole process)")
    with tempfile.TemporaryDirectory() as tmp:
        for lines in ("contour", "contour,suggestive", "contour,ridge,valley"):
            t, st = timed_process(["render", str(MODELS / "nefertiti.obj"), "-o", f"{tmp}/n.svg", "--lines", lines],
                                  repeat=3)
            parts = {k: round(v, 2) for k, v in st["stages"].items()
                     if k in ("curvature", "suggestive", "ridges_valleys", "contours", "visibility")}
            n = {k: v for k, v in st["counts"].items() if k.endswith("_segments") and v}
            print(f"{lines:22s} {t:6.2f} s   {parts}   {n}")
    print()


def textured() -> None:
    print("## Textured strokes: bunny at 2048x2048 to PNG, plain vs thick textured styles (whole process)")
    with tempfile.TemporaryDirectory() as tmp:
        base = None
        for style in ("default", "brush", "charcoal", "stylized"):
            t, _ = timed_process(["render", str(MODELS / "stanford-bunny.obj"), "-o", f"{tmp}/b.png",
                                  "--size", "2048x2048", "--style", style], repeat=3)
            base = t if base is None else base
            print(f"{style:10s} {t:6.2f} s   ({t - base:+.2f} s vs plain; target < +2 s)")
    print()


def fills() -> None:
    print("## Fills: bunny at 1024x1024 to PNG and SVG (whole process)")
    with tempfile.TemporaryDirectory() as tmp:
        for style in ("default", "toon", "stipple", "hatch", "engrave", "sketch"):
            t, st = timed_process(["render", str(MODELS / "stanford-bunny.obj"), "-o", f"{tmp}/b.png",
                                   "-o", f"{tmp}/b.svg", "--style", style], repeat=3)
            fill = {k: round(v, 2) for k, v in st["stages"].items() if k.startswith("fill_") or k == "gbuffer"}
            print(f"{style:10s} {t:6.2f} s   {fill}")
    print()


def accuracy() -> None:
    print("## Accuracy against time (npr bench accuracy --quick): bench/out/accuracy.csv, accuracy.png")
    out = ROOT / "bench" / "out"
    out.mkdir(parents=True, exist_ok=True)
    subprocess.run([NPR, "bench", "accuracy", "--quick", "--out-dir", str(out)], check=True)
    print()


SECTIONS = {"e2e": end_to_end, "sweep": sweep_vs_brute, "rays": ray_throughput, "scale": scale,
            "lines": line_types, "textured": textured, "fills": fills, "accuracy": accuracy}


def main() -> None:
    for name in SECTIONS:  # in this order, whichever were asked for (all by default)
        if not sys.argv[1:] or name in sys.argv[1:]:
            SECTIONS[name]()


if __name__ == "__main__":
    main()
