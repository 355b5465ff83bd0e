"""npr: turn 3D triangle meshes into line drawings (SVG, PNG, JSON).

    import nprcli
    nprcli.render("spot.obj", style="pencil").save("spot.svg")

Public API: :func:`render`, :func:`load`, :class:`Drawing`, :class:`Camera`, :class:`Style`,
:class:`Mesh` (see docs/api.md). They are imported on first use, so ``import nprcli`` is cheap
and loads neither numpy nor click.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

__version__ = "0.1.0"

_PUBLIC = {
    "render": ("nprcli.api", "render"),
    "load": ("nprcli.api", "load"),
    "as_style": ("nprcli.api", "as_style"),
    "Drawing": ("nprcli.drawing", "Drawing"),
    "Camera": ("nprcli.camera", "Camera"),
    "Style": ("nprcli.style.schema", "Style"),
    "Mesh": ("nprcli.mesh.mesh", "Mesh"),
    "NprError": ("nprcli.errors", "NprError"),
}

__all__ = ["Camera", "Drawing", "Mesh", "NprError", "Style", "__version__", "as_style", "load", "render"]

if TYPE_CHECKING:
    from nprcli.api import as_style, load, render
    from nprcli.camera import Camera
    from nprcli.drawing import Drawing
    from nprcli.errors import NprError
    from nprcli.mesh.mesh import Mesh
    from nprcli.style.schema import Style


def __getattr__(name: str):
    if name in _PUBLIC:
        import importlib
        module, attr = _PUBLIC[name]
        value = getattr(importlib.import_module(module), attr)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'nprcli' has no attribute '{name}'")
