"""npr: turn 3D triangle meshes into line drawings (SVG, PNG, JSON)."""

__version__ = "0.1.0"
