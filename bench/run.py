"""`make bench`: end-to-end time, stage split, sweep vs brute force, ray throughput, big general
scenes through the CLI beside Blender Line Art, large PNGs.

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


def curvature() -> None:
    """Curvature tensors of the nefertiti scan (what the pencil style's suggestive contours
    need), in process, best of 3; was a timed unit test."""
    from nprcli.mesh.curvature import vertex_curvatures
    from nprcli.mesh.load import load_objects
    from nprcli.mesh.mesh import Mesh

    print("## Curvature: vertex_curvatures on nefertiti.obj (in process, best of 3)")
    mesh = Mesh.from_objects(load_objects(MODELS / "nefertiti.obj"))
    cn = mesh.corner_normals()
    times = []
    for _ in range(3):
        t0 = time.perf_counter()
        vertex_curvatures(mesh, cn)
        times.append(time.perf_counter() - t0)
    print(f"{len(mesh.faces)} faces: {min(times):.3f} s (was ~0.2-0.3 s unloaded)")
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
from nprcli.page_policy import prefer_small_pages
prefer_small_pages()   # as the command line does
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


GNU_TIME = "/usr/bin/time"


def measured(cmd: list[str], cwd: str | None = None, timeout: float | None = None) -> tuple[float, float, str]:
    """(wall seconds, peak resident MB, output) of one command; seconds is inf when it ran past
    ``timeout`` (the command and its children are then killed). The peak comes from GNU time
    (-f %M), which forks the command from its own small process: a child forked from this one,
    as big as it may be after rendering in process, would report this process's size as its
    peak (Linux keeps the larger high-water mark across exec). NaN without GNU time."""
    import signal
    gnu = os.path.exists(GNU_TIME) and sys.platform.startswith("linux")
    with tempfile.NamedTemporaryFile("r", suffix=".rss") as rss:
        full = [GNU_TIME, "-f", "%M", "-o", rss.name, *cmd] if gnu else cmd
        t0 = time.perf_counter()
        proc = subprocess.Popen(full, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, cwd=cwd, text=True,
                                start_new_session=True)
        try:
            out, _ = proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
            return float("inf"), float("nan"), ""
        seconds = time.perf_counter() - t0
        if proc.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)} failed ({proc.returncode}):\n{out[-2000:]}")
        text = rss.read().split() if gnu else []
    peak = float(text[-1]) / 1024 if text else float("nan")
    return seconds, peak, out


def quick() -> bool:
    return "--quick" in sys.argv[1:] or os.environ.get("NPR_BENCH_QUICK", "") not in ("", "0")


ISECT_LINES = "contour,boundary,crease,intersection"
GENERAL = [  # label, npr's file, Line Art's file (the same triangles; line_art.py reads one OBJ object)
    ("36 bunnies rotated+scaled, 1 object, PLY", "bunnies36.ply", "bunnies36.obj"),
    ("36 bunnies rotated+scaled, 1 object, OBJ", "bunnies36.obj", "bunnies36.obj"),
    ("fertility subdivided x4, connected, OBJ", "fertility4.obj", "fertility4.obj"),
    ("assembly of 420 parts, GLB nodes", "assembly.glb", "assembly.obj"),
]
LINE_ART = Path(os.environ.get("NPR_LINE_ART", ROOT.parent / "shared" / "anchors" / "line_art.py"))


def general() -> None:
    """Big scenes that are not copies, through the whole CLI from files, side by side with
    Blender Line Art on the same triangles and camera (when blender is installed)."""
    import shutil

    from bench import scenes

    repeat = 1 if quick() else 3
    timeout = float(os.environ.get("NPR_BENCH_TIMEOUT", "60"))
    rows = GENERAL[::3] if quick() else GENERAL  # quick: the PLY scene and the assembly
    blender = shutil.which(os.environ.get("NPR_BLENDER", "blender"))
    have_la = blender is not None and LINE_ART.exists()
    print("## General scenes: whole `npr render` from files (1024x1024 SVG, default style), "
          "Line Art on the same triangles and view")
    paths = scenes.build(MODELS)
    print(f"(scene files in {scenes.cache_dir()}; best and median of {repeat} run(s), npr and Line Art alternating;"
          f" peak = the process's peak resident memory; a run past {timeout:.0f} s (NPR_BENCH_TIMEOUT) is"
          " stopped and not repeated)")
    if not have_la:
        print("(blender not found: Line Art columns skipped; install Debian's blender to compare)")
    camera = scenes.line_art_camera()
    with tempfile.TemporaryDirectory() as tmp:   # the first big render on a machine compiles the kernels
        warm = measured([NPR, "render", str(paths["bunnies36.obj"]), "-o", f"{tmp}/w.svg", *camera,
                         "--lines", ISECT_LINES], timeout=max(timeout, 120))[0]
    print(f"(one untimed run first: {warm:.1f} s; it fills numba's cache of the compiled kernels, which a machine's"
          " first big render compiles)")
    la_done: dict = {}  # Line Art runs per (file, intersections): the PLY and OBJ rows share them
    faces: dict = {}
    head = f"{'scene':40s} {'int.':>4s} {'faces':>8s} {'npr best':>8s} {'median':>7s} {'peak MB':>7s}"
    if have_la:
        head += f" {'LA best':>8s} {'median':>7s} {'peak MB':>7s} {'ratio':>6s}"
    print(head + "  top npr stages (best run)")

    def secs(t):
        return f">{timeout:.0f}" if t == float("inf") else f"{t:.2f}"

    with tempfile.TemporaryDirectory() as tmp:
        for label, name, la_name in rows:
            for isect in (False, True):
                lines = ["--lines", ISECT_LINES] if isect else []
                la_key = (la_name, isect)
                npr_runs, la_runs = [], la_done.get(la_key, [])
                for _ in range(repeat):
                    if not npr_runs or npr_runs[-1][0] != float("inf"):
                        stats_path = Path(tmp) / "stats.json"
                        t, peak, _ = measured([NPR, "render", str(paths[name]), "-o", f"{tmp}/o.svg", *camera,
                                               *lines, "--stats", str(stats_path)], timeout=timeout)
                        stats = json.loads(stats_path.read_text()) if t != float("inf") else None
                        stats_path.unlink(missing_ok=True)
                        npr_runs.append((t, peak, stats))
                    if have_la and la_key not in la_done:
                        t, peak, out = measured([blender, "-b", "--factory-startup", "-P", str(LINE_ART), "--",
                                                 str(paths[la_name]), f"{tmp}/la_", f"isect={int(isect)}"],
                                                cwd=tmp, timeout=timeout)
                        la_runs.append((t, peak, out))
                la_done[la_key] = la_runs
                best = min(npr_runs, key=lambda r: r[0])
                med = statistics.median(r[0] for r in npr_runs)
                if best[2]:
                    faces[name] = best[2]["counts"]["faces"]
                peak = max(r[1] for r in npr_runs)
                row = (f"{label:40s} {'yes' if isect else 'no':>4s} {faces.get(name, 0):8d} {secs(best[0]):>8s} "
                       f"{secs(med):>7s} {'-' if np.isnan(peak) else f'{peak:.0f}':>7s}")
                if have_la:
                    la_med = statistics.median(r[0] for r in la_runs)
                    ratio = f"{med / la_med:5.2f}x" if np.isfinite(med) else f">{timeout / la_med:4.1f}x"
                    row += (f" {secs(min(r[0] for r in la_runs)):>8s} {secs(la_med):>7s} "
                            f"{max(r[1] for r in la_runs):7.0f} {ratio:>6s}")
                top = sorted(best[2]["stages"].items(), key=lambda kv: -kv[1])[:4] if best[2] else []
                print(row + "  " + ", ".join(f"{k} {v:.2f}" for k, v in top), flush=True)
    print("(ratio = npr median / Line Art median, whole processes: Line Art's includes Blender's start-up and OBJ"
          " import, npr's its imports and file reading; target <= 0.5x. --quick or NPR_BENCH_QUICK=1: one run of"
          " two scenes)")
    print()


def png_large() -> None:
    """The bunny as a 4096 x 4096 PNG: rasterization alone (in process) and the whole process,
    peak memory, and agreement with cairosvg rendering the SVG of the same drawing."""
    import io

    from PIL import Image

    import nprcli

    print("## Large PNG: bunny at 4096x4096 (exact-coverage AA; target <= 1 s rasterizing, <= 500 MB)")
    model = MODELS / "stanford-bunny.obj"
    with tempfile.TemporaryDirectory() as tmp:
        for style in ("default", "pencil"):
            drawing = nprcli.render(model, style=style, size=(4096, 4096))
            ras = []
            for _ in range(3):
                t0 = time.perf_counter()
                img = drawing.image()
                ras.append(time.perf_counter() - t0)
            from nprcli.output.png import render_pixels
            from nprcli.output.png_encode import encode_png
            pixels = render_pixels(drawing)
            t0 = time.perf_counter()
            png = encode_png(pixels, runs=drawing.fills.raster is None)   # as Drawing.to_png
            enc = time.perf_counter() - t0
            whole = [measured([NPR, "render", str(model), "-o", f"{tmp}/b.png", "--size", "4096x4096",
                               "--style", style]) for _ in range(1 if quick() else 3)]
            agree = ""
            try:
                import cairosvg
                ref = Image.open(io.BytesIO(cairosvg.svg2png(bytestring=drawing.to_svg(), output_width=4096,
                                                             output_height=4096)))
                grey = [_grey(im) for im in (img, ref)]
                line = (grey[0] < 254.5) | (grey[1] < 254.5)
                d = np.abs(grey[0] - grey[1])[line]
                agree = (f"   vs cairosvg on {int(line.sum())} line px: mean {d.mean():.2f}, "
                         f"p99 {np.percentile(d, 99):.1f}")
                try:   # a maintained rasterizer on the same marks, when installed
                    from bench.skia_raster import skia_rgba
                    t0 = time.perf_counter()
                    sk = skia_rgba(drawing)
                    t_sk = time.perf_counter() - t0
                    gs = _grey(Image.fromarray(sk, "RGBA"))
                    ds = np.abs(gs - grey[1])[line | (gs < 254.5)]
                    agree += (f"\n{'':8s} skia-python on the same marks: {t_sk:.2f} s (paths built in Python), "
                              f"vs cairosvg mean {ds.mean():.2f}, p99 {np.percentile(ds, 99):.1f}")
                except ImportError:
                    agree += "   (skia-python not installed: no comparison with it)"
            except ImportError:
                agree = "   (cairosvg not installed: no agreement check)"
            print(f"{style:8s} rasterize {min(ras):.2f} s (best of 3), PNG encoding {enc:.2f} s "
                  f"({len(png) / 1e6:.1f} MB); whole process {min(w[0] for w in whole):.2f} s, "
                  f"peak {max(w[1] for w in whole):.0f} MB{agree}")
    print()


def _grey(img) -> np.ndarray:
    rgba = np.asarray(img.convert("RGBA"), np.float64)
    a = rgba[..., 3:4] / 255.0
    return (rgba[..., :3] * a + 255.0 * (1 - a)) @ np.array([0.299, 0.587, 0.114])


def turntable() -> None:
    from bench import turntable as section
    section.run(MODELS, quick())


def visibility() -> None:
    from bench import visibility_cost
    visibility_cost.run(MODELS, quick())


SECTIONS = {"e2e": end_to_end, "sweep": sweep_vs_brute, "rays": ray_throughput, "scale": scale,
            "lines": line_types, "textured": textured, "fills": fills, "png": png_large, "general": general,
            "turntable": turntable, "visibility": visibility, "curvature": curvature, "accuracy": accuracy}


def main() -> None:
    """`python -m bench.run [--quick] [SECTION ...]`: the sections asked for (all by default), in
    this order; --quick (or NPR_BENCH_QUICK=1) runs the general scenes once each, two of them."""
    from nprcli.page_policy import prefer_small_pages
    prefer_small_pages()   # in-process timings under the command line's page policy (and its children)
    asked = [a for a in sys.argv[1:] if not a.startswith("--")]
    for name in SECTIONS:
        if not asked or name in asked:
            SECTIONS[name]()


if __name__ == "__main__":
    main()
