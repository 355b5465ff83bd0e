"""The library's front door: load a model, render it in memory, get a Drawing.

    import nprcli
    drawing = nprcli.render("spot.obj", style="pencil", view=(120, 15))
    drawing.save("spot.svg")          # or .png / .json; to_svg(), to_png(), to_json()

Nothing here imports click: the command line is one client of these functions.
"""

from __future__ import annotations

import dataclasses
import os
from typing import Sequence, Union

from nprcli.camera import Camera
from nprcli.drawing import Drawing
from nprcli.mesh.mesh import Mesh
from nprcli.stats import Stats
from nprcli.style.schema import Style, load_style, style_from_dict

StyleLike = Union[None, str, os.PathLike, dict, Style]


def load(path: str | os.PathLike) -> Mesh:
    """Read and clean a mesh file (OBJ, OFF, PLY, STL, GLB, GLTF): welded seams, degenerate and
    duplicate faces dropped, winding made consistent. Raises NprError on a bad file."""
    from nprcli.request import load_model
    return load_model(str(path), Stats())


def as_style(style: StyleLike) -> Style:
    """A Style from a bundled name (``"pencil"``), a YAML path, a dict shaped like the YAML, a
    Style, or None (the default style). Raises StyleError naming the key path."""
    if style is None:
        return load_style(None)
    if isinstance(style, Style):
        return style
    if isinstance(style, dict):
        return style_from_dict(style)
    return load_style(os.fspath(style))


def render(model: str | os.PathLike | Mesh, style: StyleLike = None, camera: Camera | None = None, *,
           view: tuple[float, float] | None = None, size: tuple[int, int] | None = None,
           lines: Sequence[str] | None = None, seed: int | None = None, hidden: bool = False,
           tolerance: float | None = None, full_qi: bool = False, sections=None, plotter: bool = False,
           page: str | None = None, landscape: bool = False, margin_mm: float | None = None) -> Drawing:
    """Render one view of ``model`` (a path or a mesh from :func:`load`) into a Drawing.

    style: see :func:`as_style`. camera: a :class:`Camera` (its width and height are the image
    size), or None to orbit the model at ``view`` = (azimuth, elevation) degrees (35, 20 by
    default), fitted to an image of ``size`` = (width, height) px (the style's page size, else
    1024 x 1024). lines: line types to draw instead of the style's (``["contour", "crease"]``).
    seed: for jitter and fills (the style's seed, else 0). hidden: also draw hidden lines
    (dashed grey) when the style has no line set for them. tolerance: contour refinement in px
    (the style's by default; 0 = none). full_qi: count every surface in front of hidden
    strokes (the ``qi`` of ``to_json()``, as ``npr render -o x.json`` does) instead of
    stopping at the first. sections: section planes, rows (x, y, z, nx, ny, nz) (the style's
    ``sections`` by default): what lies on the side of the normal is removed and the cut closed.
    plotter: what a pen plotter draws (the style's plotter mode, see README "Plotting"). page:
    a paper (``"a4"``, ``"letter"``, ``"300x200mm"``) the drawing is fitted to, ``landscape``
    across, ``margin_mm`` from every edge (the style's page otherwise).
    """
    from nprcli.mesh.section import sectioned
    from nprcli.page import page_layout
    from nprcli.request import CameraSpec, RenderRequest, draw_view, effective_style, load_model, make_camera

    stats = Stats()
    name = getattr(model, "name", None) if isinstance(model, Mesh) else os.fspath(model)
    req = RenderRequest(model=str(name or "mesh"), outputs=[], style=as_style(style),
                        camera=CameraSpec(view=tuple(view) if view is not None else None),
                        size=tuple(size) if size is not None else None,
                        lines=list(lines) if lines is not None else None, hidden=hidden, seed=seed,
                        tolerance=tolerance, sections=sections, plotter=plotter, paper=page,
                        landscape=landscape, margin_mm=margin_mm)
    st = effective_style(req)
    mesh = model if isinstance(model, Mesh) else load_model(req.model, stats)
    mesh = sectioned(mesh, st.sections, stats)
    if camera is None:
        layout = page_layout(st.page, req.size)
        camera = make_camera(req.camera, mesh, layout.width, layout.height, layout.margin)
    drawing, _ = draw_view(req, st, mesh, camera, stats, int(camera.width), int(camera.height),
                           all_strokes=full_qi)
    return dataclasses.replace(drawing, stats=stats.as_dict())


__all__ = ["Camera", "Drawing", "Mesh", "Style", "as_style", "load", "render"]
