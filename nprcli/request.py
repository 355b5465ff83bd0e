"""One render request, from a model file and a style to output files: what the CLI and batch
jobs call (the library's :func:`nprcli.render` shares its steps). Reads like the pipeline it
runs: load, cameras, and per view the pipeline, styling and fills composed into a Drawing."""

from __future__ import annotations

import dataclasses
import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from nprcli import __version__, jit
from nprcli.camera import Camera, orbit_camera
from nprcli.drawing import Drawing, StyledStroke, compose
from nprcli.errors import NprError, excerpt, shorten
from nprcli.fills.geometry import FillOutput
from nprcli.lines.features import LINE_TYPES
from nprcli.mesh.mesh import Mesh
from nprcli.mesh.section import sectioned
from nprcli.mesh.stdin import display_name, load_input
from nprcli.output.atomic import OutputSet, check_destination, write_atomic
from nprcli.output.formats import FORMATS, format_of  # noqa: F401  (callers of render name formats by path)
from nprcli.output.piped import STDOUT, PipedOutputSet
from nprcli.page import page_layout, paper_mm
from nprcli.pipeline import Features, Pipeline
from nprcli.stats import Stats
from nprcli.style.plotting import pen_width_px, plot_layers
from nprcli.style.schema import Dash, LineSet, Select, Style, style_hash
from nprcli.style.shading import build_layers, drawn_depth_range, needed_data, point_attributes, selects
from nprcli.visibility.stroke_joins import join_strokes


@dataclass
class CameraSpec:
    """Camera flags as given; unset fields are chosen to fit the model."""

    view: tuple[float, float] | None = None
    eye: tuple | None = None
    target: tuple | None = None
    up: tuple = (0.0, 1.0, 0.0)
    fov: float = 30.0
    ortho: bool = False
    margin: float | None = None


@dataclass
class RenderRequest:
    model: str
    outputs: list[tuple[str, str]]             # (path, format)
    style: Style = field(default_factory=Style)
    camera: CameraSpec = field(default_factory=CameraSpec)
    size: tuple[int, int] | None = None
    lines: list[str] | None = None
    hidden: bool = False
    seed: int | None = None
    tolerance: float | None = None             # px; None = the style's
    frames: int | None = None                  # turntable frames (orbit)
    camera_path: str | None = None             # JSON camera path file (one frame per camera)
    methods: dict = field(default_factory=dict)  # Features overrides: method, visibility, ...
    sections: list | None = None               # section planes (X, Y, Z, NX, NY, NZ); replace the style's
    plotter: bool = False                      # plotter mode on any style (style.plotter.enabled)
    paper: str | None = None                   # a4, a3, letter, WxHmm: page.paper (size from mm and dpi)
    landscape: bool = False                    # page.landscape
    margin_mm: float | None = None             # page.margin_mm
    stats_path: str | None = None              # write the stats JSON here, in the same set as the outputs
    input_format: str | None = None            # obj, ply...: the model's format when it is - (standard input)


def build_fills(style: Style, pipe: Pipeline, seed: int, plotter: bool) -> FillOutput:
    """Run the fills the style asks for, in order (each is a stage of its own)."""
    from nprcli.fills import run_fills
    return run_fills(style, pipe, seed, plotter)


def with_sections(style: Style, sections: list | None) -> Style:
    """The style with the request's section planes (they replace the style's), and the cut's
    outline drawn: when no line set selects ``section``, every one that draws boundaries or
    creases draws it too."""
    if sections is not None:
        style = dataclasses.replace(style, sections=[tuple(float(x) for x in p) for p in sections])
    if not style.sections or any("section" in ls.select.types for ls in style.line_sets):
        return style
    sets = [dataclasses.replace(ls, select=dataclasses.replace(ls.select, types=list(ls.select.types) + ["section"]))
            if {"boundary", "crease"} & set(ls.select.types) else ls for ls in style.line_sets]
    return dataclasses.replace(style, line_sets=sets)


def effective_style(req: RenderRequest) -> Style:
    """Apply CLI overrides (--lines, --hidden, --plotter, the page) to the style: CLI > style
    file > defaults."""
    style = page_overrides(req, req.style)
    if req.plotter:
        style = dataclasses.replace(style, plotter=dataclasses.replace(style.plotter, enabled=True))
    sets = list(style.line_sets)
    if req.lines:
        sets = [dataclasses.replace(ls, select=dataclasses.replace(ls.select, types=list(req.lines)))
                for ls in sets]
    if req.hidden and not any(ls.select.visibility != "visible" or ls.select.qi for ls in sets):
        first = sets[0]
        sets.append(LineSet(name="hidden", select=Select(types=list(first.select.types), visibility="hidden"),
                            color="#808080", thickness=max(0.5, 0.6 * first.thickness), cap="butt",
                            dash=Dash(4.0, 3.0), pen=first.pen + 1))
    return with_sections(dataclasses.replace(style, line_sets=sets), req.sections)


def page_overrides(req: RenderRequest, style: Style) -> Style:
    """The style's page with the request's paper, orientation and mm margin (a paper replaces
    the page's pixel size)."""
    page = style.page
    if req.paper is not None:
        try:
            paper_mm(req.paper)
        except ValueError as exc:
            raise NprError(f"page: {exc}") from None
        page = dataclasses.replace(page, paper=req.paper, size=None)
    if req.landscape:
        page = dataclasses.replace(page, landscape=True)
    if req.margin_mm is not None:
        page = dataclasses.replace(page, margin_mm=float(req.margin_mm))
    return style if page == style.page else dataclasses.replace(style, page=page)


def make_camera(spec: CameraSpec, mesh: Mesh, width: int, height: int, margin) -> Camera:
    """The camera of ``spec`` fitted to the image; ``margin``: a fraction of the image, or
    (fraction of the width, fraction of the height)."""
    if spec.eye is not None:
        target = spec.target if spec.target is not None else 0.5 * (mesh.bounds[0] + mesh.bounds[1])
        cam = Camera(np.array(spec.eye, float), np.array(target, float), np.array(spec.up, float),
                     width, height, spec.fov, spec.ortho)
        if spec.ortho:  # fit the orthographic extent around the given view
            c = (mesh.vertices - cam.target) @ cam.rotation.T
            mx, my = margin if isinstance(margin, tuple) else (margin, margin)
            half = max(np.abs(c[:, 1]).max() / max(1e-6, 1 - 2 * my),
                       np.abs(c[:, 0]).max() * height / width / max(1e-6, 1 - 2 * mx))
            cam.ortho_height = 2 * max(half, 1e-12 * mesh.diagonal)
        return cam
    view = spec.view if spec.view is not None else (35.0, 20.0)
    return orbit_camera(mesh.vertices, width, height, view, spec.fov, spec.ortho, margin,
                        up=spec.up, target=spec.target, bounds=mesh.bounds)


def frame_path(path: str, frame: int) -> str:
    """``out.svg`` -> ``out-0007.svg``; a path with ``{frame}`` (format spec allowed) is formatted."""
    if "{frame" in path:
        try:
            return path.format(frame=frame)
        except (ValueError, KeyError, IndexError, AttributeError) as exc:
            raise NprError(f"{path}: bad {{frame}} field in the output name ({exc})") from None
    p = Path(path)
    return str(p.with_name(f"{p.stem}-{frame:04d}{p.suffix}"))


def frame_cameras(req: RenderRequest, mesh: Mesh, width: int, height: int, margin: float) -> list[Camera]:
    """One camera, or ``req.frames`` of them: a turntable orbit (the azimuth steps 360/N from
    the --view azimuth, distance fitted once for the whole turn) or a camera path file."""
    if req.camera_path:
        return load_camera_path(req.camera_path, width, height, req.camera)
    if not req.frames:
        return [make_camera(req.camera, mesh, width, height, margin)]
    az0, el = req.camera.view if req.camera.view is not None else (35.0, 20.0)
    cams = [orbit_camera(mesh.vertices, width, height, (az0 + 360.0 * k / req.frames, el), req.camera.fov,
                         req.camera.ortho, margin, up=req.camera.up, target=req.camera.target,
                         bounds=mesh.bounds)
            for k in range(req.frames)]
    if not req.camera.ortho:  # one distance for the whole turn, so the model does not breathe
        dist = max(float(np.linalg.norm(c.eye - c.target)) for c in cams)
        cams = [Camera(c.target + (c.eye - c.target) / np.linalg.norm(c.eye - c.target) * dist, c.target,
                       c.up, width, height, c.fov_deg, False) for c in cams]
    return cams


CAMERA_PATH_KEYS = ("eye", "target", "up", "fov")
FOV_RANGE = (0.01, 179.0)     # degrees, as the --fov flag accepts
MAX_PATH_CAMERAS = 100_000    # as many frames as --frames allows


def load_camera_path(path: str, width: int, height: int, spec: CameraSpec) -> list[Camera]:
    """A JSON list of {"eye": [x,y,z], "target": [x,y,z], "up": [x,y,z]?, "fov": deg?}, each
    checked as the camera flags are; NprError naming the file and the entry."""
    try:
        items = json.loads(Path(path).read_bytes())
    except FileNotFoundError:
        raise NprError(f"{path}: no such camera path file") from None
    except IsADirectoryError:
        raise NprError(f"{path}: is a directory, not a camera path file") from None
    except OSError as exc:
        raise NprError(f"{path}: cannot read camera path ({exc.strerror or exc})") from None
    except (ValueError, RecursionError) as exc:   # bad JSON or UTF-8; nesting too deep
        raise NprError(f"{path}: bad camera path (not JSON: {shorten(exc, 80) or 'nested too deep'})") from None
    if not isinstance(items, list):
        raise NprError(f"{path}: bad camera path (expected a JSON list of cameras)")
    if not items:
        raise NprError(f"{path}: the camera path has no cameras")
    if len(items) > MAX_PATH_CAMERAS:
        raise NprError(f"{path}: {len(items)} cameras, more than {MAX_PATH_CAMERAS} frames")
    return [_path_camera(it, f"{path}: camera {i}", width, height, spec) for i, it in enumerate(items)]


def _path_camera(item, where: str, width: int, height: int, spec: CameraSpec) -> Camera:
    """One camera path entry as a Camera, or NprError("FILE: camera I: problem")."""
    if not isinstance(item, dict):
        raise NprError(f"{where}: expected an object with eye and target")
    unknown = [k for k in item if k not in CAMERA_PATH_KEYS]
    if unknown:
        raise NprError(f"{where}: unknown key {excerpt(unknown[0])} (known: {', '.join(CAMERA_PATH_KEYS)})")
    for key in ("eye", "target"):
        if key not in item:
            raise NprError(f"{where}: no '{key}'")
    eye, target = _point(item["eye"], where, "eye"), _point(item["target"], where, "target")
    up = _point(item.get("up", spec.up), where, "up")
    fov = item.get("fov", spec.fov)
    if isinstance(fov, bool) or not isinstance(fov, (int, float)) or \
            not FOV_RANGE[0] <= fov <= FOV_RANGE[1]:
        raise NprError(f"{where}: fov must be a number of degrees in [{FOV_RANGE[0]:g}, {FOV_RANGE[1]:g}], "
                       f"got {excerpt(json.dumps(fov))[1:-1]}")
    view = target - eye
    if not np.linalg.norm(view) > 0:
        raise NprError(f"{where}: eye and target are the same point")
    if not np.linalg.norm(up) > 0:
        raise NprError(f"{where}: up is the zero vector")
    if np.linalg.norm(np.cross(view / np.linalg.norm(view), up / np.linalg.norm(up))) < 1e-9:
        raise NprError(f"{where}: up is parallel to the view direction (eye to target)")
    return Camera(eye, target, up, width, height, float(fov), spec.ortho)


def _point(value, where: str, key: str) -> np.ndarray:
    """[x, y, z] of finite numbers as a (3,) array."""
    ok = isinstance(value, (list, tuple)) and len(value) == 3 and all(
        isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
    out = np.array(value, np.float64) if ok else None
    if out is None or not np.isfinite(out).all():
        raise NprError(f"{where}: {key} must be [x, y, z] of finite numbers, got {excerpt(json.dumps(value))[1:-1]}")
    return out


def is_sequence(req: RenderRequest) -> bool:
    return bool(req.frames or req.camera_path)


def check_outputs(req: RenderRequest) -> None:
    """Every output (and the stats file) can be written and names a known format: checked
    before any work, so a run never fails on its last output after replacing the first."""
    if is_sequence(req) and any(p == STDOUT for p, _ in req.outputs):
        raise NprError("-: standard output takes one drawing, not a frame sequence")
    paths = [(frame_path(p, 0) if is_sequence(req) else p, fmt) for p, fmt in req.outputs]
    seen = set()
    for path, fmt in paths + ([(req.stats_path, "json")] if req.stats_path else []):
        if fmt not in FORMATS:
            raise NprError(f"{path}: unknown output format '{fmt}' (known: {', '.join(FORMATS)})")
        if path == STDOUT:
            continue
        key = os.path.normcase(os.path.abspath(path))
        if key in seen:
            raise NprError(f"{path}: the same output is given twice")
        seen.add(key)
        check_destination(path)


def render(req: RenderRequest, stats: Stats | None = None, mesh: Mesh | None = None,
           outputs: OutputSet | None = None) -> dict:
    """Run one render (or a frame sequence) and write every requested output. Returns the
    stats dict (summed over frames).

    The outputs of the whole run (every frame of a sequence, and the stats file) are one set:
    they replace the old files together once all are written, so a failed or interrupted run
    leaves every old output as it was. With ``outputs`` given, the files are staged in it and
    the caller commits (and may add files of its own first). An output ``-`` is standard
    output, written after the files (it needs a PipedOutputSet)."""
    if outputs is None:
        with PipedOutputSet() as own:
            result = render(req, stats, mesh, own)
            own.commit()
        return result
    stats = stats or Stats()
    kernel_calls = dict(jit.calls)
    if not isinstance(outputs, PipedOutputSet) and any(p == STDOUT for p, _ in req.outputs):
        raise NprError("-: standard output is not one of this run's outputs")
    check_outputs(req)
    style = effective_style(req)
    check_line_types(style)
    given = mesh
    mesh = sectioned(load_model(req.model, stats, mesh, req.input_format), style.sections, stats)
    layout = page_layout(style.page, req.size, req.camera.margin)
    width, height, margin = layout.width, layout.height, layout.margin
    try:
        cameras = frame_cameras(req, mesh, int(width), int(height), margin)
    except ValueError as exc:
        raise NprError(f"{display_name(req.model)}: bad camera ({exc})") from None
    sequence = len(cameras) > 1 or is_sequence(req)
    owned = given is None   # loaded here: nothing after this run's last view uses it
    caster = tracker = None
    json_out = any(fmt == "json" for _, fmt in req.outputs)   # JSON lists every stroke, hidden too
    for k, camera in enumerate(cameras):
        drawing, pipe = draw_view(req, style, mesh, camera, stats, int(width), int(height), caster, tracker,
                                  all_strokes=json_out, last_view=owned and k == len(cameras) - 1)
        for path, fmt in req.outputs:
            with stats.stage(f"write_{fmt}"):
                outputs.add(frame_path(path, k) if sequence else path, drawing.encode(fmt))
        # the BVH, the view-independent topology and the silhouette search carry over
        if pipe.caster is not None and pipe.caster.mesh is mesh:
            caster = pipe.caster
        tracker = pipe.tracker
    if sequence:
        stats.count("frames", len(cameras))
    for name, n in sorted(jit.calls.items()):   # which compiled kernels ran (big meshes only)
        if n > kernel_calls.get(name, 0):
            stats.count(f"compiled_{name}", n - kernel_calls.get(name, 0))
    if req.stats_path:
        outputs.add(req.stats_path, stats_json(stats.as_dict()))
    return stats.as_dict()


def load_model(path: str, stats: Stats, mesh: Mesh | None = None, input_format: str | None = None) -> Mesh:
    """The cleaned mesh of a model file, or of standard input in ``input_format`` when
    ``path`` is ``-`` (or ``mesh`` when given), with at least one face."""
    if mesh is None:
        with stats.stage("load"):
            mesh = Mesh.from_objects(load_input(path, input_format), take=True)   # the readers' own arrays
    if len(mesh.faces) == 0:
        r = mesh.report
        raise NprError(f"{display_name(path)}: no usable faces ({r.degenerate_dropped} degenerate, "
                       f"{r.near_degenerate_dropped} near-degenerate and "
                       f"{r.duplicate_faces_dropped} duplicate faces dropped)")
    stats.count("faces", len(mesh.faces))
    stats.count("vertices", len(mesh.vertices))
    return mesh


def check_line_types(style: Style) -> None:
    for ls in style.line_sets:
        for t in ls.select.types:
            if t not in LINE_TYPES:
                raise NprError(f"unknown line type '{t}' (known: {', '.join(LINE_TYPES)})")


def draw_view(req: RenderRequest, style: Style, mesh: Mesh, camera: Camera, stats: Stats, width: int,
              height: int, caster=None, tracker=None, all_strokes: bool = False,
              last_view: bool = False) -> tuple[Drawing, Pipeline]:
    """One view of a loaded mesh: pipeline, styling, fills, composed into a Drawing.
    ``all_strokes``: trace hidden strokes' QI in full even when no line set draws them (a
    JSON output lists every stroke). ``last_view``: no later view uses ``mesh``, so its
    caches may go once the view's refined copy exists (Mesh.release_caches)."""
    check_line_types(style)
    check_view_memory(req, style, width, height)
    types = tuple(sorted({t for ls in style.line_sets for t in ls.select.types}, key=LINE_TYPES.index))
    need = needed_data(style)
    hidden = "hidden" in need or all_strokes
    tol = req.tolerance if req.tolerance is not None else style.features.tolerance
    feats = Features(types, style.features.crease_angle, style.features.silhouette, hidden, tol or None,
                     **req.methods)
    pipe = Pipeline(mesh, camera, feats, stats, caster, tracker=tracker, last_view=last_view)
    strokes = pipe.strokes
    with stats.stage("joins"):   # pieces of one line drawn alike become one stroke
        joined = join_strokes(strokes, lambda s: tuple(i for i, ls in enumerate(style.line_sets) if selects(ls, s)))
    stats.count("strokes_joined", len(strokes) - len(joined))
    stats.count("strokes", len(joined) - len(strokes))   # strokes, strokes_hidden: as drawn, joined
    stats.count("strokes_hidden", sum(s.qi > 0 for s in joined) - sum(s.qi > 0 for s in strokes))
    strokes = joined
    seed = req.seed if req.seed is not None else (style.seed or 0)
    plotter = style.plotter.enabled
    with stats.stage("style"):
        line_layers = build_layers(style, strokes, camera, seed, plotter, stats)
        styled = styled_strokes(style, strokes, camera)
    fills = build_fills(style, pipe, seed, plotter) if style.fills else FillOutput()
    if plotter:   # what one pen per layer draws: passes, hatched regions, joined and ordered
        with stats.stage("plot"):
            fills, layers = plot_layers(style, fills, line_layers)
    else:
        layers = compose(fills.layers, line_layers, fills)
    stats.count("marks", sum(len(layer.marks) for layer in layers))
    pen_px = pen_width_px(style) if plotter else None
    meta = {"generator": f"npr {__version__}", "model": Path(display_name(req.model)).name, "style": style.name,
            "style_hash": style_hash(style), "seed": seed}
    drawing = Drawing(width, height, style.page.dpi, style.page.background, layers, strokes, styled, fills,
                      meta, camera, pen_px, stats.as_dict(), paper_size(req, style, width, height))
    return drawing, pipe


def check_view_memory(req: RenderRequest, style: Style, width: int, height: int) -> None:
    """Refuse an image size whose per-pixel work (the PNG, the G-buffer of fills, image-space
    edges or z-buffer visibility) would not fit in memory, naming the first PNG output (else
    the first output, else the model)."""
    from nprcli.memory import check_memory, png_band_rows, view_bytes
    pngs = [path for path, fmt in req.outputs if fmt == "png"]
    gbuffer = bool(style.fills) or req.methods.get("method") == "image" or \
        req.methods.get("visibility") == "zbuffer"
    if not pngs and not gbuffer:
        return
    what = (pngs or [path for path, _ in req.outputs] or [req.model])[0]
    parts = (["PNG"] if pngs else []) + (["G-buffer"] if gbuffer else [])
    check_memory(what, f"a {width}x{height} {' with its '.join(parts)}",
                 view_bytes(width, height, bool(pngs), gbuffer, tuple(style.fills),
                            band_rows=png_band_rows() if pngs else None))


def paper_size(req: RenderRequest, style: Style, width: int, height: int) -> tuple[float, float] | None:
    """The paper's (width, height) mm when the style's page is a paper and the image is its
    size in px (not an explicit --size or camera); else None."""
    if style.page.paper is None or req.size is not None:
        return None
    layout = page_layout(style.page)
    return layout.size_mm if (layout.width, layout.height) == (width, height) else None


def styled_strokes(style: Style, strokes: list, camera: Camera) -> list[list[StyledStroke]]:
    """Per stroke, every line set that selects it with its per-point width and colour (the
    stroke's first colour: a line set colours a stroke by one rule along it)."""
    drange = drawn_depth_range(style, strokes)
    out = []
    for s in strokes:
        row = []
        for ls in style.line_sets:
            if selects(ls, s):
                w, c = point_attributes(ls, s, np.arange(len(s.xy)), s.xy, camera, drange)
                row.append(StyledStroke(ls.name, w, "#%02x%02x%02x" % tuple(int(round(255 * v)) for v in c[0])))
        out.append(row)
    return out


def stats_json(stats: dict) -> bytes:
    return (json.dumps(stats, indent=2) + "\n").encode()


def write_stats(dest: str, stats: dict) -> None:
    if dest == "-":
        import sys
        sys.stdout.write(stats_json(stats).decode())
    else:
        write_atomic(dest, stats_json(stats))
