"""`npr bench accuracy`: what every accuracy knob costs in time, against analytic ground truth.

Each knob is swept over its settings; each row records the error (with its unit) and the
seconds it took. Scenes: a unit sphere (perspective, eye on the z axis: its contour is a
circle of angular radius asin(1/D)) and a torus (orthographic, contour solved per meridian).
"""

from __future__ import annotations

import csv
import time

import numpy as np

from nprcli.bench.accuracy_fast import FAST_KNOBS
from nprcli.bench.scenes import (
    SIZE,
    Row,
    _length,
    _time,
    hausdorff,
    sphere_scene,
    torus_scene,
    two_sphere_scene,
    two_sphere_truth,
)
from nprcli.camera import Camera
from nprcli.mesh.shapes import as_mesh, icosphere, torus
from nprcli.pipeline import Features, Pipeline


def contour_method(quick: bool) -> list[Row]:
    rows = []
    subs = (1, 2, 3) if quick else (1, 2, 3, 4, 5)
    tors = (16, 32, 64) if quick else (16, 32, 64, 128)
    tols = (0.25, 0.05) if quick else (0.5, 0.25, 0.1, 0.05, 0.02)
    scenes = [("sphere", f"icosphere{s}", lambda s=s: sphere_scene(s)) for s in subs]
    scenes += [("torus", f"torus{n}", lambda n=n: torus_scene(n)) for n in tors]
    for scene, res, make in scenes:
        mesh, cam, truth = make()
        true_len = _length(truth, closed=True)
        # the shapes are smooth: no edge of even the coarsest mesh is a crease (crease_angle 90)
        common = dict(hidden_needed=True, crease_angle=90.0)
        methods = [("mesh-silhouette", Features(types=("silhouette",), silhouette=True, **common), "silhouette")]
        methods.append(("interpolated", Features(types=("contour",), **common), "contour"))
        for tol in tols:
            refined = Features(types=("contour",), refine_tolerance=tol, **common)
            methods.append((f"refined-{tol}px", refined, "contour"))
        for name, feats, kind in methods:
            def run():
                p = Pipeline(mesh, cam, feats)
                return p.chains, p
            secs, (pl, p) = _time(run, 1 if quick else 3)
            xy, _ = cam.project(pl.points)
            from nprcli.lines.features import TYPE_CODE
            lines = [xy[a:b] for a, b, k in zip(pl.offsets[:-1], pl.offsets[1:], pl.kind)
                     if k == TYPE_CODE[kind]]  # only the method measured (not occluder-only chains)
            err = hausdorff(lines, truth)
            ratio = _length(lines, closed=False) / true_len
            rows.append(Row("contour_method", f"{name}@{res}", err, "px_hausdorff", secs, scene, ratio))
    return rows


def visibility_method(quick: bool) -> list[Row]:
    """One ray per elementary segment vs fixed-step chop-and-cast (ln), against a dense chop."""
    from nprcli.lines.features import TYPE_CODE
    from nprcli.visibility.elementary import _qi_on_pieces
    from nprcli.visibility.raycast import RayCaster

    rows = []
    mesh, cam, _ = torus_scene(64)
    # a second object in front: a sphere partly covering the torus
    v2, f2 = icosphere(3, 0.45, (0.6, -0.9, 0.35))
    v1, f1 = torus(1.0, 0.4, 64, 32)
    mesh = as_mesh((v1, f1), (v2, f2))
    feats = Features(types=("contour", "boundary", "crease"), hidden_needed=True)
    base = Pipeline(mesh, cam, feats)
    proj, seg = base.projected, base.segments
    caster = RayCaster(mesh)
    base.caster = caster
    start, chain, local = proj.piece_arrays()
    a, b = proj.xy[start], proj.xy[start + 1]
    plen = np.hypot(*(b - a).T)

    def chop(step):
        """Sample positions (piece, t, weight) every ``step`` px along every piece."""
        n = np.maximum(1, np.ceil(plen / step).astype(int))
        piece = np.repeat(np.arange(len(plen)), n)
        k = np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)
        t = (k + 0.5) / n[piece]
        w = plen[piece] / n[piece]
        return piece, t, w

    def cast(piece, t):
        return _qi_on_pieces(proj, seg, piece, t, caster, cam) > 0

    drawn = np.isin(proj.lines.kind[chain], [TYPE_CODE[k] for k in feats.types])
    ref_piece, ref_t, ref_w = chop(0.05)
    keep = drawn[ref_piece]
    ref_piece, ref_t, ref_w = ref_piece[keep], ref_t[keep], ref_w[keep]
    ref = cast(ref_piece, ref_t)
    total = ref_w.sum()

    def ours():
        el = Pipeline(mesh, cam, feats)
        el.caster = caster
        _ = el.projected  # not part of the visibility cost
        before = caster.rays_cast
        t0 = time.perf_counter()
        vis = el.visibility
        return el, vis, time.perf_counter() - t0, caster.rays_cast - before

    _, (p2, vis, secs, n_rays) = _time(ours, 1 if quick else 3)
    el, qi = vis.elementary, vis.qi
    # label every reference sample by the elementary segment containing it
    po = proj.lines.piece_offsets()
    u = (ref_piece - po[chain[ref_piece]]) + ref_t
    key = chain[ref_piece] * 1e7 + u
    ekey0 = el.chain * 1e7 + el.u0
    idx = np.clip(np.searchsorted(ekey0, key, side="right") - 1, 0, len(ekey0) - 1)
    mine = qi[idx] > 0
    err = float(ref_w[mine != ref].sum() / total)
    rows.append(Row("visibility", "elementary-segments", err, "mislabelled_length_fraction", secs,
                    "torus+sphere", rays=n_rays))
    plen = np.where(drawn, plen, 0.0)  # chop only the drawn curves
    for step in ((8, 2, 0.5) if quick else (16, 8, 4, 2, 1, 0.5)):
        piece, t, w = chop(step)
        keep = drawn[piece]
        piece, t, w = piece[keep], t[keep], w[keep]

        def run():
            return cast(piece, t)
        secs, lab = _time(run, 1 if quick else 3)
        # map each reference sample to the chop sample covering it
        nper = np.maximum(1, np.ceil(plen / step).astype(int))
        off = np.concatenate([[0], np.cumsum(nper)[:-1]])
        k = np.minimum((ref_t * nper[ref_piece]).astype(int), nper[ref_piece] - 1)
        full = np.zeros(int(nper.sum()), bool)
        full[(off[piece] + np.minimum((t * nper[piece]).astype(int), nper[piece] - 1))] = lab
        theirs = full[off[ref_piece] + k]
        err = float(ref_w[theirs != ref].sum() / total)
        rows.append(Row("visibility", f"chop-{step}px", err, "mislabelled_length_fraction", secs,
                        "torus+sphere", rays=len(piece)))
    return rows


def self_radius_knob(quick: bool) -> list[Row]:
    """The grazing-ray neighbourhood: too small wrongly hides a convex sphere's contour, too
    large lets real occluders through. Error: the hidden-length fraction of sphere A's contour
    minus the analytic one (two spheres), plus the wrongly hidden fraction of a lone sphere
    seen from close by (coarse mesh, refined)."""
    from nprcli.visibility import elementary as vis

    rows = []
    saved = vis.SELF_RADIUS_EDGES
    truth = two_sphere_truth()
    for radius in (0.0, 1.0, 2.0, 4.0, 8.0, 16.0):
        vis.SELF_RADIUS_EDGES = radius
        try:
            mesh, cam = two_sphere_scene(3)
            lone = as_mesh(icosphere(1))
            near_cam = Camera([1.2, 0.7, 1.5], [0, 0, 0], [0, 1, 0], SIZE, SIZE, 60.0)

            def run():
                a = Pipeline(mesh, cam, Features(types=("contour",), hidden_needed=True, crease_angle=90.0,
                                                 refine_tolerance=0.1)).strokes
                b = Pipeline(lone, near_cam, Features(types=("contour",), hidden_needed=True, crease_angle=90.0,
                                                      refine_tolerance=0.02)).strokes
                return a, b
            secs, (two, one) = _time(run, 1)
            a_strokes = [s for s in two if s.obj == 0]
            frac = sum(s.length() for s in a_strokes if s.qi > 0) / max(sum(s.length() for s in a_strokes), 1e-9)
            wrong = sum(s.length() for s in one if s.qi > 0) / max(sum(s.length() for s in one), 1e-9)
            rows.append(Row("self_radius", f"{radius}edges", abs(frac - truth) + wrong,
                            "hidden_fraction_error", secs, "two spheres + lone sphere"))
        finally:
            vis.SELF_RADIUS_EDGES = saved
    return rows


def simplify_knob(quick: bool) -> list[Row]:
    from nprcli.style.shading import simplify

    rows = []
    mesh, cam, truth = sphere_scene(5)
    p = Pipeline(mesh, cam, Features(types=("contour",), refine_tolerance=0.05))
    lines = [s.xy for s in p.strokes]
    for tol in (0.0, 0.05, 0.1, 0.25, 0.5, 1.0, 2.0):
        secs, kept = _time(lambda: [line[simplify(line, tol)] for line in lines], 3)
        err = hausdorff(kept, truth)
        n = sum(len(k) for k in kept)
        rows.append(Row("simplify", f"{tol}px ({n} points)", err, "px_hausdorff", secs, "sphere"))
    return rows


KNOBS = {"contour_method": contour_method, "visibility": visibility_method,
         "self_radius": self_radius_knob, "simplify": simplify_knob}


KNOBS.update(FAST_KNOBS)


def run_all(quick: bool, knobs=None) -> list[Row]:
    rows = []
    for name, fn in KNOBS.items():
        if knobs and name not in knobs:
            continue
        rows += fn(quick)
    return rows


COLUMNS = ("knob", "setting", "error", "error_unit", "seconds", "scene", "length_ratio", "rays")


def read_csv(path) -> list[Row]:
    """Rows back from accuracy.csv (to re-plot without re-measuring); NprError naming the file
    (and line) unless it is such a file with at least one row."""
    from nprcli.errors import NprError, shorten
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            reader = csv.DictReader(fh)
            missing = [c for c in COLUMNS if c not in (reader.fieldnames or ())]
            if missing:
                raise NprError(f"{path}: not an accuracy CSV (no column {', '.join(missing)})")
            rows = [_row(r, f"{path}:{reader.line_num}") for r in reader]
    except UnicodeDecodeError:
        raise NprError(f"{path}: not an accuracy CSV (not UTF-8 text)") from None
    except csv.Error as exc:
        raise NprError(f"{path}: not an accuracy CSV ({shorten(exc)})") from None
    except OSError as exc:
        raise NprError(f"{path}: cannot read ({exc.strerror or exc})") from None
    if not rows:
        raise NprError(f"{path}: no rows to plot")
    return rows


def _row(r: dict, where: str) -> Row:
    """One CSV record as a Row: errors and seconds finite and >= 0, rays a count."""
    from nprcli.errors import NprError, excerpt

    def number(col, allow_nan=False):
        text = r.get(col)
        try:
            value = float(text)
        except (TypeError, ValueError):
            raise NprError(f"{where}: {col}: not a number: {excerpt(text or '')}") from None
        if not 0 <= value <= 1e100 and not (allow_nan and np.isnan(value)):   # the plot's decades stay finite
            raise NprError(f"{where}: {col}: must be a number from 0 to 1e100, got {excerpt(text)}")
        return value

    if None in r or any(r.get(c) is None for c in COLUMNS):
        raise NprError(f"{where}: expected {len(COLUMNS)} fields")
    rays = r["rays"]
    if not (rays.isascii() and rays.isdigit()):
        raise NprError(f"{where}: rays: not a count: {excerpt(rays)}")
    return Row(r["knob"], r["setting"], number("error"), r["error_unit"], number("seconds"), r["scene"],
               number("length_ratio", allow_nan=True), int(rays))


def csv_bytes(rows: list[Row]) -> bytes:
    """accuracy.csv's content."""
    import io
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(COLUMNS)
    for r in rows:
        w.writerow([r.knob, r.setting, f"{r.error:.6g}", r.error_unit, f"{r.seconds:.6f}", r.scene,
                    f"{r.length_ratio:.6g}", r.rays])
    return buf.getvalue().encode()


def write_csv(rows: list[Row], path) -> None:
    from nprcli.output.atomic import write_atomic
    write_atomic(path, csv_bytes(rows))


def write_plot(rows: list[Row], path) -> None:
    """accuracy.png: error against time, one panel per knob (contours split by scene)."""
    from nprcli.output.atomic import write_atomic
    write_atomic(path, plot_png(rows))


def plot_png(rows: list[Row]) -> bytes:
    """accuracy.png's content: error against time, one panel per knob (contours by scene)."""
    import io

    from nprcli.bench.plot import grid_plot

    def series_of(sel, label_of):
        out: dict = {}
        for r in sel:
            x, y = out.setdefault(label_of(r), ([], []))
            x.append(max(r.seconds, 1e-6))
            y.append(max(r.error, 1e-6))
        return out

    panels = []
    for scene in ("sphere", "torus"):
        sel = [r for r in rows if r.knob == "contour_method" and r.scene == scene]
        if sel:
            panels.append((f"contour method on the {scene} (points: mesh resolutions)", "seconds",
                           "Hausdorff px", series_of(sel, lambda r: r.setting.split("@")[0])))
    groups = {}
    for r in rows:
        if r.knob != "contour_method":
            groups.setdefault(r.knob, []).append(r)
    import re

    def method_of(r: Row) -> str:
        """The method a setting belongs to: its name without the number swept."""
        if r.setting.startswith("chop"):
            return "chop-and-cast (ln)"
        name = re.sub(r"-?[0-9.]+(px|edges)?$", "", re.split(r"[@ (]", r.setting)[0])
        return name or r.knob

    for knob, sel in groups.items():
        panels.append((knob, "seconds", sel[0].error_unit, series_of(sel, method_of)))
    img = grid_plot(panels)
    buf = io.BytesIO()
    img.save(buf, format="PNG")
    return buf.getvalue()
