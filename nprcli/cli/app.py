"""The ``npr`` command line: a thin layer over :mod:`nprcli.request` and the library."""

from __future__ import annotations

import json

import click

from nprcli import jit
from nprcli.cli.options import (
    ReportingGroup,
    check_stdin,
    floats as _floats,
    lines as _lines,
    output_formats,
    paper as _paper,
    quiet_warnings,
    size as _size,
    verbosity,
    verbosity_options,
)
from nprcli.cli.sheet import planes as _planes, sheet
from nprcli.errors import NprError
from nprcli.page_policy import prefer_small_pages

INPUT_FORMATS = ("obj", "off", "ply", "stl", "glb", "gltf")   # nprcli.mesh.stdin.INPUT_FORMATS, without its imports


@click.group(cls=ReportingGroup)
@click.version_option(package_name="npr")
@verbosity_options
def main(verbose, quiet):
    """npr turns 3D triangle meshes into line drawings: SVG, PNG and JSON.

    A MODEL of - is read from standard input (with --input-format), an output -o - goes to
    standard output (with --format)."""
    prefer_small_pages()
    jit.SKIP_BLAS_CHECK = True   # the command line runs only npr's kernels (see nprcli/jit.py)
    ctx = click.get_current_context()
    ctx.with_resource(quiet_warnings(verbosity(ctx)))


@main.command()
@click.argument("model")
@click.option("-o", "--output", "outputs", multiple=True, required=True,
              help="Output file (.svg, .png, .json), or - for standard output (with --format); repeat to write "
                   "several from one render.")
@click.option("--format", "fmt", type=click.Choice(["svg", "png", "json"]),
              help="Output format of -o - and of names without a known extension (default: from the extension).")
@click.option("--input-format", type=click.Choice(INPUT_FORMATS, case_sensitive=False), default=None,
              help="Format of the model when MODEL is - (read from standard input).")
@click.option("--style", default=None, help="Bundled style name or a style YAML file (see 'npr style list').")
@click.option("--seed", type=click.IntRange(min=0), default=None, help="Random seed for jitter (default 0).")
@click.option("--view", callback=_floats(2),
              help="AZ,EL in degrees: orbit about the model centre, distance chosen to fit.")
@click.option("--eye", callback=_floats(3), help="Camera position X,Y,Z.")
@click.option("--target", callback=_floats(3), help="Point looked at X,Y,Z (default: model centre).")
@click.option("--up", callback=_floats(3), default="0,1,0", show_default=True, help="Up vector X,Y,Z.")
@click.option("--fov", type=click.FloatRange(0.01, 179, min_open=False), default=30.0, show_default=True,
              help="Vertical field of view, degrees.")
@click.option("--ortho", is_flag=True, help="Orthographic camera.")
@click.option("--size", callback=_size, help="Image size WxH in pixels (default 1024x1024).")
@click.option("--margin", type=click.FloatRange(0, 0.45), default=None,
              help="Margin as a fraction of the image (default 0.05).")
@click.option("--page", "paper", callback=_paper, default=None,
              help="Paper: a0-a5, letter, legal, tabloid or WxHmm (e.g. 300x200mm). The drawing is fitted to it, "
                   "the SVG has its size in mm, the PNG mm / 25.4 * dpi pixels (page.dpi, 96 by default).")
@click.option("--landscape", is_flag=True, help="With --page: the long side across.")
@click.option("--margin-mm", type=click.FloatRange(min=0), default=None, help="Margin on every side in mm.")
@click.option("--plotter", is_flag=True,
              help="Plotter mode on any style: what one pen per layer draws (style plotter.pen_width): wide "
                   "strokes as parallel passes, fills hatched, strokes joined and ordered for little pen travel.")
@click.option("--lines", callback=_lines, help="Comma list of line types, e.g. contour,crease (overrides the style).")
@click.option("--hidden", is_flag=True, help="Also draw hidden lines (grey, dashed, own layer).")
@click.option("--tolerance", type=click.FloatRange(min=0), default=None,
              help="Adaptive refinement near contours: max image-space error in px (default 0.25; 0 = off).")
@click.option("--method", type=click.Choice(["object", "image"]), default="object", show_default=True,
              help="object: contours and mesh edges in object space; image: Sobel edges on the G-buffer.")
@click.option("--image-edges", type=click.Choice(["color", "depth", "normal", "combined"]), default="combined",
              show_default=True, help="With --method image: which buffer the edges come from.")
@click.option("--visibility", "visibility", type=click.Choice(["rays", "zbuffer", "appel"]), default="rays",
              show_default=True, help="rays: one Embree ray per elementary segment (exact); zbuffer: depth "
              "buffer comparison; appel: one ray per chain, QI propagated at crossings.")
@click.option("--silhouette-search", type=click.Choice(["exhaustive", "random", "auto"]), default="exhaustive",
              show_default=True, help="random: Markosian et al.'s randomized search (seeded by the previous frame); "
                                      "auto: random where it is likely faster (big smooth meshes), else exhaustive.")
@click.option("--fraction", type=click.FloatRange(0, 1, min_open=True), default=0.02, show_default=True,
              help="With --silhouette-search random: fraction of edges sampled (tracing the loops found "
                   "tests more; --stats counts all).")
@click.option("--frames", type=click.IntRange(1, 100000), default=None,
              help="Render N frames (a turntable with --orbit); outputs get -0000, -0001... or a {frame} field.")
@click.option("--orbit", is_flag=True, help="With --frames: orbit the camera 360 degrees about the model.")
@click.option("--camera-path", type=click.Path(), default=None,
              help="JSON list of cameras {eye, target, up?, fov?}: one frame each.")
@click.option("--section", "sections", multiple=True, callback=_planes, metavar="X,Y,Z,NX,NY,NZ",
              help="Section plane (repeatable): what lies on the side the normal points to is removed and "
                   "the cut closed by a face; its outline is the line type 'section' (replaces the style's "
                   "sections).")
@click.option("--stats", "stats_dest", default=None,
              help="Write stage times and counts as JSON to PATH, or - for stdout.")
@verbosity_options
def render(model, outputs, fmt, input_format, style, seed, view, eye, target, up, fov, ortho, size, margin,
           lines, hidden, tolerance, method, image_edges, visibility, silhouette_search, fraction,
           frames, orbit, camera_path, sections, stats_dest, paper, landscape, margin_mm, plotter,
           verbose, quiet):
    """Render MODEL (OBJ, OFF, PLY, STL, GLB, GLTF; - reads standard input) to a line drawing.

    Line types: contour (smooth contours interpolated inside triangles), silhouette (mesh edges
    between front and back faces; automatic: only along creases), boundary (open edges), crease
    (dihedral angle above the style's crease_angle, 30 degrees by default). Visibility is exact:
    curves are split at 2D intersections and cusps and each piece gets its quantitative
    invisibility (qi) from one Embree ray. JSON lists every stroke with its qi.
    """
    from nprcli.request import CameraSpec, RenderRequest, render as run, write_stats
    from nprcli.style.schema import load_style

    level = verbosity(click.get_current_context())
    check_stdin(model, input_format)
    outs = output_formats(outputs, fmt, stats_dest=stats_dest)
    st = load_style(style)
    cam = CameraSpec(view=view, eye=eye, target=target, up=up, fov=fov, ortho=ortho, margin=margin)
    if target is not None and eye is None and view is None:
        cam.view = None
    if frames and not orbit and not camera_path and frames > 1:
        raise NprError("--frames: say how the camera moves (--orbit or --camera-path)")
    req = RenderRequest(model, outs, st, cam, size, lines, hidden, seed, tolerance, frames, camera_path,
                        dict(method=method, image_edges=image_edges, visibility=visibility,
                             silhouette_search=silhouette_search, fraction=fraction),
                        stats_path=stats_dest if stats_dest != "-" else None)
    if method == "image" and not lines:
        req.lines = ["image-edge"]
    if paper and size:
        raise NprError("--page and --size both set the image size: give one")
    if margin is not None and margin_mm is not None:
        raise NprError("--margin and --margin-mm both set the margin: give one")
    req.plotter, req.paper, req.landscape, req.margin_mm = plotter, paper, landscape, margin_mm
    req.sections = list(sections) or None
    req.input_format = input_format.lower() if input_format else None
    stats = _run_reported(run, req, level)
    if stats_dest == "-":
        write_stats(stats_dest, stats)


def _run_reported(run, req, level: str) -> dict:
    """``run(req, stats)`` with the stages reported on stderr as ``level`` asks: verbose, each
    stage as it finishes; on a terminal and not quiet, the progress line of a long render."""
    import sys
    import time
    from pathlib import Path

    from nprcli.mesh.stdin import display_name
    from nprcli.progress import ReportingStats, StageReporter, progress_delay

    t0 = time.perf_counter()
    reporter = StageReporter(sys.stderr, verbose=level == "verbose", progress=level != "quiet",
                             label=f"{Path(display_name(req.model)).name}: ", delay=progress_delay())
    with quiet_warnings(level), reporter:
        stats = run(req, ReportingStats(reporter))
        if level == "verbose":
            paths = [p for p, _ in req.outputs] + ([req.stats_path] if req.stats_path else [])
            wrote = ", ".join("standard output" if p == "-" else p for p in paths)
            reporter.message(f"npr: wrote {wrote} in {time.perf_counter() - t0:.3f} s")
    return stats


@main.command()
@click.argument("model")
@click.option("--json", "as_json", is_flag=True, help="Print JSON instead of text.")
@click.option("--input-format", type=click.Choice(INPUT_FORMATS, case_sensitive=False), default=None,
              help="Format of the model when MODEL is - (read from standard input).")
def info(model, as_json, input_format):
    """Print what was loaded from MODEL (- reads standard input): objects, faces, topology, cleaning."""
    from nprcli.mesh.mesh import Mesh
    from nprcli.mesh.stdin import display_name, load_input

    check_stdin(model, input_format)
    objects = load_input(model, input_format.lower() if input_format else None)
    mesh = Mesh.from_objects(objects)
    r = mesh.report
    data = {
        "file": display_name(model),
        "objects": [{"name": o.name, "faces": int((mesh.face_object == i).sum())} for i, o in enumerate(objects)],
        **_label_counts(mesh),
        "faces": int(len(mesh.faces)),
        "vertices": int(len(mesh.vertices)),
        "components": mesh.component_count(),
        "boundary_edges": int(len(mesh.boundary_edges)),
        "nonmanifold_edges": int(len(mesh.nonmanifold_edges)),
        "seams_welded": r.welded,
        "degenerate_faces_dropped": r.degenerate_dropped,
        "near_degenerate_faces_dropped": r.near_degenerate_dropped,
        "sliver_vertices_merged": r.sliver_vertices_merged,
        "t_junctions_split": r.t_junctions_split,
        "duplicate_faces_dropped": r.duplicate_faces_dropped,
        "unreferenced_vertices_dropped": r.unreferenced_dropped,
        "zero_area_faces": r.zero_area,
        "faces_reoriented": r.faces_reoriented,
        "bounding_box": [[float(v) for v in mesh.bounds[0]], [float(v) for v in mesh.bounds[1]]],
    }
    if as_json:
        click.echo(json.dumps(data, indent=2))
        return
    for k, v in data.items():
        if k in ("objects", "materials", "groups"):
            click.echo(f"{k}: {len(v)}")
            for o in v:
                click.echo(f"  {o['name']}: {o['faces']} faces")
        else:
            click.echo(f"{k}: {v}")


def _label_counts(mesh) -> dict:
    """{"materials": [{name, faces}], "groups": [...]} of the faces (OBJ usemtl and g, glTF
    materials), the names line sets and fills select by."""
    import numpy as np

    labels = mesh.labels
    out = {}
    for kind in ("material", "group"):
        rows = []
        if labels is not None:
            codes, names = getattr(labels, kind), getattr(labels, f"{kind}_names")
            count = np.bincount(codes[codes >= 0], minlength=len(names))
            rows = [{"name": n, "faces": int(c)} for n, c in zip(names, count)]
        out[f"{kind}s"] = rows
    return out


@main.group()
def style():
    """List, show, check bundled and custom style files."""


@style.command("list")
def style_list():
    """List the bundled styles."""
    from nprcli.style.schema import bundled_names, load_style

    for name in bundled_names():
        click.echo(f"{name:12s} {load_style(name).description}")


@style.command("show")
@click.argument("name")
def style_show(name):
    """Print a style with every default filled in (YAML)."""
    import yaml

    from nprcli.style.schema import load_style, style_to_dict

    click.echo(yaml.safe_dump(style_to_dict(load_style(name)), sort_keys=False), nl=False)


@style.command("check")
@click.argument("file")
def style_check(file):
    """Validate a style file; prints 'ok' or FILE:LINE:COL: key.path: message."""
    from nprcli.style.schema import load_style

    st = load_style(file)
    click.echo(f"{file}: ok ({len(st.line_sets)} line sets)")


@style.command("schema")
def style_schema():
    """Print the JSON Schema of style files (for editor completion)."""
    from nprcli.style.schema import json_schema

    click.echo(json.dumps(json_schema(), indent=2))


@main.group()
def schema():
    """JSON Schemas of npr's files: the JSON output and style files."""


@schema.command("json")
def schema_json():
    """Print the JSON Schema of the JSON output (-o drawing.json); its "version" is the format's."""
    from nprcli.output.json_doc import json_schema

    click.echo(json.dumps(json_schema(), indent=2))


@schema.command("style")
def schema_style():
    """Print the JSON Schema of style files (the same as 'npr style schema')."""
    from nprcli.style.schema import json_schema

    click.echo(json.dumps(json_schema(), indent=2))


@main.group()
def bench():
    """Benchmarks that are part of the product (accuracy against time)."""


@bench.command("accuracy")
@click.option("--quick", is_flag=True, help="Fewer settings: finishes in under a minute.")
@click.option("--out-dir", default=".", show_default=True, help="Where accuracy.csv and accuracy.png go.")
@click.option("--knob", "knobs", multiple=True, help="Only these knobs (repeatable).")
@click.option("--from-csv", type=click.Path(exists=True, dir_okay=False), default=None,
              help="Re-plot an existing accuracy.csv instead of measuring.")
def bench_accuracy(quick, out_dir, knobs, from_csv):
    """Sweep every accuracy knob against analytic ground truth; write accuracy.csv and
    accuracy.png (error against time per knob) and print the table."""
    from pathlib import Path

    from nprcli.bench.accuracy import KNOBS, csv_bytes, plot_png, read_csv, run_all
    from nprcli.output.atomic import write_atomic

    for k in knobs:
        if k not in KNOBS:
            raise NprError(f"--knob: unknown knob '{k}' (known: {', '.join(KNOBS)})")
    out = Path(out_dir)
    if not out.is_dir():
        raise NprError(f"{out_dir}: no such folder")
    rows = read_csv(from_csv) if from_csv else run_all(quick, knobs or None)
    table, plot = csv_bytes(rows), plot_png(rows)   # both made before either file is replaced
    write_atomic(out / "accuracy.csv", table)
    write_atomic(out / "accuracy.png", plot)
    click.echo(f"{'knob':15s} {'setting':34s} {'error':>10s} {'unit':28s} {'seconds':>9s} {'len ratio':>9s}")
    for r in rows:
        click.echo(f"{r.knob:15s} {r.setting:34s} {r.error:10.4g} {r.error_unit:28s} {r.seconds:9.4f} "
                   f"{r.length_ratio:9.3f}")
    click.echo(f"wrote {out / 'accuracy.csv'} and {out / 'accuracy.png'}")


from nprcli.cli.batch import batch  # noqa: E402  (the batch command lives in its own module)
from nprcli.cli.diff import diff  # noqa: E402
from nprcli.cli.edges import edges  # noqa: E402

main.add_command(batch)
main.add_command(diff)
main.add_command(edges)
main.add_command(sheet)

if __name__ == "__main__":
    main()
