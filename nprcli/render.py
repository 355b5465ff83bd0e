"""One render, from a model file and a style to output files: the library entry point the CLI
(and batch jobs) call. Reads like the pipeline it runs."""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from nprcli import __version__
from nprcli.output.atomic import write_atomic
from nprcli.camera import Camera, orbit_camera
from nprcli.cli.options import format_of  # noqa: F401  (re-exported for callers of render)
from nprcli.errors import NprError
from nprcli.lines.features import LINE_TYPES
from nprcli.mesh.mesh import Mesh
from nprcli.mesh.load import load_objects
from nprcli.pipeline import Features, Pipeline
from nprcli.stats import Stats
from nprcli.style.schema import Dash, LineSet, Select, Style, style_hash
from nprcli.style.shading import build_layers, needed_data, point_attributes

FORMATS = ("svg", "png", "json")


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


@dataclass
class FillOutput:
    """What the fill stages made: raster (H, W, 4) float RGBA in 0..1 for PNG (None: nothing),
    svg: SVG element strings (flat regions, dots), layers: vector marks (hatch lines, stipple
    dots) that are strokes like any other and draw below the line layers."""

    raster: np.ndarray | None = None
    svg: list = field(default_factory=list)
    layers: list = field(default_factory=list)


def build_fills(style: Style, pipe: Pipeline, seed: int, plotter: bool) -> FillOutput:
    """Run the fills the style asks for, in order (each is a stage of its own)."""
    from nprcli.fills import run_fills
    return run_fills(style, pipe, seed, plotter)


def effective_style(req: RenderRequest) -> Style:
    """Apply CLI overrides (--lines, --hidden) to the style: CLI > style file > defaults."""
    style = req.style
    sets = list(style.line_sets)
    if req.lines:
        sets = [dataclasses.replace(ls, select=dataclasses.replace(ls.select, types=list(req.lines)))
                for ls in sets]
    if req.hidden and not any(ls.select.visibility != "visible" or ls.select.qi for ls in sets):
        first = sets[0]
        sets.append(LineSet(name="hidden", select=Select(types=list(first.select.types), visibility="hidden"),
                            color="#808080", thickness=max(0.5, 0.6 * first.thickness), cap="butt",
                            dash=Dash(4.0, 3.0), pen=first.pen + 1))
    return dataclasses.replace(style, line_sets=sets)


def make_camera(spec: CameraSpec, mesh: Mesh, width: int, height: int, margin: float) -> Camera:
    if spec.eye is not None:
        target = spec.target if spec.target is not None else 0.5 * (mesh.bounds[0] + mesh.bounds[1])
        cam = Camera(np.array(spec.eye, float), np.array(target, float), np.array(spec.up, float),
                     width, height, spec.fov, spec.ortho)
        if spec.ortho:  # fit the orthographic extent around the given view
            c = (mesh.vertices - cam.target) @ cam.rotation.T
            half = max(np.abs(c[:, 1]).max(), np.abs(c[:, 0]).max() * height / width) / max(1e-6, 1 - 2 * margin)
            cam.ortho_height = 2 * max(half, 1e-12 * mesh.diagonal)
        return cam
    view = spec.view if spec.view is not None else (35.0, 20.0)
    return orbit_camera(mesh.vertices, width, height, view, spec.fov, spec.ortho, margin,
                        up=spec.up, target=spec.target, bounds=mesh.bounds)


def frame_path(path: str, frame: int) -> str:
    """``out.svg`` -> ``out-0007.svg``; a path with ``{frame}`` (format spec allowed) is formatted."""
    if "{frame" in path:
        return path.format(frame=frame)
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


def load_camera_path(path: str, width: int, height: int, spec: CameraSpec) -> list[Camera]:
    """A JSON list of {"eye": [x,y,z], "target": [x,y,z], "up": [x,y,z]?, "fov": deg?}."""
    try:
        items = json.loads(Path(path).read_text())
        cams = [Camera(np.array(it["eye"], float), np.array(it["target"], float),
                       np.array(it.get("up", spec.up), float), width, height, float(it.get("fov", spec.fov)),
                       spec.ortho) for it in items]
    except FileNotFoundError:
        raise NprError(f"{path}: no such camera path file") from None
    except (ValueError, KeyError, TypeError) as exc:
        raise NprError(f"{path}: bad camera path ({type(exc).__name__}: {exc})") from None
    if not cams:
        raise NprError(f"{path}: the camera path has no cameras")
    return cams


def render(req: RenderRequest, stats: Stats | None = None, mesh: Mesh | None = None) -> dict:
    """Run one render (or a frame sequence) and write every requested output atomically.
    Returns the stats dict (summed over frames)."""
    stats = stats or Stats()
    style = effective_style(req)
    for ls in style.line_sets:
        for t in ls.select.types:
            if t not in LINE_TYPES:
                raise NprError(f"--lines: unknown line type '{t}' (known: {', '.join(LINE_TYPES)})")
    if mesh is None:
        with stats.stage("load"):
            mesh = Mesh.from_objects(load_objects(req.model))
    if len(mesh.faces) == 0:
        r = mesh.report
        raise NprError(f"{req.model}: no usable faces ({r.degenerate_dropped} degenerate, "
                       f"{r.near_degenerate_dropped} near-degenerate and {r.duplicate_faces_dropped} "
                       f"duplicate faces dropped)")
    stats.count("faces", len(mesh.faces))
    stats.count("vertices", len(mesh.vertices))
    width, height = req.size or style.page.size or (1024, 1024)
    margin = req.camera.margin if req.camera.margin is not None else style.page.margin
    try:
        cameras = frame_cameras(req, mesh, int(width), int(height), margin)
    except ValueError as exc:
        raise NprError(f"{req.model}: bad camera ({exc})") from None
    sequence = len(cameras) > 1 or bool(req.frames) or bool(req.camera_path)
    caster = tracker = None
    for k, camera in enumerate(cameras):
        outputs = [(frame_path(p, k), f) for p, f in req.outputs] if sequence else req.outputs
        pipe = render_view(req, style, mesh, camera, stats, caster, outputs, int(width), int(height), tracker)
        # the BVH, the view-independent topology and the silhouette search carry over
        if pipe.caster is not None and pipe.caster.mesh is mesh:
            caster = pipe.caster
        tracker = pipe.tracker
    if sequence:
        stats.count("frames", len(cameras))
    return stats.as_dict()


def render_view(req: RenderRequest, style: Style, mesh: Mesh, camera: Camera, stats: Stats, caster,
                outputs, width: int, height: int, tracker=None) -> Pipeline:
    """One view of a loaded mesh: pipeline, styling, fills, outputs."""
    types = tuple(sorted({t for ls in style.line_sets for t in ls.select.types}, key=LINE_TYPES.index))
    need = needed_data(style)
    hidden = "hidden" in need or any(fmt == "json" for _, fmt in outputs)  # JSON lists every stroke
    tol = req.tolerance if req.tolerance is not None else style.features.tolerance
    feats = Features(types, style.features.crease_angle, style.features.silhouette, hidden, tol or None,
                     **req.methods)
    pipe = Pipeline(mesh, camera, feats, stats, caster, tracker=tracker)
    strokes = pipe.strokes
    seed = req.seed if req.seed is not None else (style.seed or 0)
    plotter = style.plotter.enabled
    with stats.stage("style"):
        layers = build_layers(style, strokes, camera, seed, plotter, stats)
    fills = build_fills(style, pipe, seed, plotter) if style.fills else None
    if fills is not None:
        layers = fills.layers + layers
        for i, layer in enumerate(layers):  # one numbering for fill and line layers: unique ids
            layer.index = i + 1
    stats.count("marks", sum(len(l.marks) for l in layers))
    pen_px = style.plotter.pen_width / 25.4 * style.page.dpi if plotter else None
    meta = {"generator": f"npr {__version__}", "model": Path(req.model).name, "style": style.name,
            "style_hash": style_hash(style), "seed": seed}
    for path, fmt in outputs:
        with stats.stage(f"write_{fmt}"):
            data = _encode(fmt, layers, strokes, style, camera, width, height, meta, pen_px, fills)
            write_atomic(path, data)
    return pipe


def _encode(fmt, layers, strokes, style, camera, width, height, meta, pen_px, fills=None) -> bytes:
    if fmt == "svg":
        from nprcli.output.svg import write_svg
        return write_svg(layers, width, height, style.page.dpi, style.page.background, meta,
                         pen_px, fills.svg if fills is not None else ()).encode()
    if fmt == "png":
        import io

        from nprcli.output.png import render_png
        img = render_png(layers, width, height, style.page.background, pen_px,
                         fills.raster if fills is not None else None)
        buf = io.BytesIO()
        img.save(buf, format="PNG")
        return buf.getvalue()
    from nprcli.output.json_doc import drawing_json
    from nprcli.style.shading import depth_range, selects
    drange = depth_range(strokes)
    styled = {}
    for i, s in enumerate(strokes):
        for ls in style.line_sets:
            if selects(ls, s):
                w, c = point_attributes(ls, s, np.arange(len(s.xy)), s.xy, camera, drange)
                styled[i] = {"line_set": ls.name, "width": np.round(w, 4).tolist(),
                             "color": "#%02x%02x%02x" % tuple(int(round(255 * v)) for v in c[0])}
                break
    return drawing_json(strokes, width, height, styled, meta).encode()


def write_stats(dest: str, stats: dict) -> None:
    text = json.dumps(stats, indent=2) + "\n"
    if dest == "-":
        import sys
        sys.stdout.write(text)
    else:
        write_atomic(dest, text.encode())
