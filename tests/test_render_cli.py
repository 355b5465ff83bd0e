"""Every shared model renders through the CLI (in process) to SVG, PNG and JSON; info and style
commands."""

from __future__ import annotations

import json

import numpy as np
import pytest
import trimesh
from PIL import Image

from tests.support import MODELS, REPO, icosphere, npr, trimesh_parts, write_obj

MODEL_FILES = sorted(p for p in MODELS.iterdir() if p.suffix.lower() in
                     {".obj", ".off", ".ply", ".stl", ".glb", ".gltf"}) if MODELS.is_dir() else []


def test_models_folder_present():
    assert MODELS.is_dir(), f"test models not found at {MODELS} (set NPR_MODELS)"
    assert len(MODEL_FILES) >= 5


@pytest.mark.parametrize("model", MODEL_FILES, ids=[p.name for p in MODEL_FILES])
def test_model_renders_all_formats(model, tmp_path):
    svg, png, js = tmp_path / "o.svg", tmp_path / "o.png", tmp_path / "o.json"
    res = npr("render", model, "-o", svg, "-o", png, "-o", js, "--size", "400x400")
    assert res.exit_code == 0, res.stderr
    assert res.stderr == ""
    text = svg.read_text()
    assert text.startswith("<?xml") and text.rstrip().endswith("</svg>")
    assert "<polyline" in text or "<polygon" in text or "<path" in text
    img = Image.open(png)
    img.load()
    assert img.size == (400, 400)
    grey = np.asarray(img.convert("L"))
    assert (grey < 128).sum() > 50, "no ink in the PNG"
    doc = json.loads(js.read_text())
    assert doc["width"] == 400 and doc["height"] == 400
    assert doc["strokes"]
    assert any(s["qi"] == 0 for s in doc["strokes"])
    for s in doc["strokes"]:
        pts = np.asarray(s["points"], np.float64)
        assert pts.ndim == 2 and pts.shape[1] == 2 and len(pts) >= 2
        assert np.isfinite(pts).all()
        assert len(s["depth"]) == len(pts) == len(s["face"])
    vis = np.concatenate([np.asarray(s["points"]) for s in doc["strokes"] if s["qi"] == 0])
    # the fitted camera keeps the visible drawing inside the image
    assert vis.min() > -1 and vis.max() < 401


def test_info_teapot_text():
    res = npr("info", MODELS / "teapot.obj", check=True)
    out = res.stdout
    for key in ("faces:", "components:", "boundary_edges:"):
        assert key in out, out
    vals = dict(line.split(": ", 1) for line in out.splitlines() if ": " in line and not line.startswith(" "))
    assert int(vals["faces"]) > 6000
    assert int(vals["components"]) >= 3  # MODELS.md: 3 components
    assert int(vals["boundary_edges"]) > 0


def test_info_teapot_json():
    res = npr("info", MODELS / "teapot.obj", "--json", check=True)
    data = json.loads(res.stdout)
    assert data["faces"] > 6000 and data["components"] >= 3 and data["boundary_edges"] > 0
    assert data["seams_welded"] > 0  # 403 duplicate vertices
    assert len(data["bounding_box"]) == 2


def test_style_list_has_pencil():
    res = npr("style", "list", check=True)
    names = [line.split()[0] for line in res.stdout.splitlines() if line.strip()]
    assert "pencil" in names
    assert {"default", "ink", "technical", "sketchy"} <= set(names)


def test_style_schema_is_json():
    res = npr("style", "schema", check=True)
    schema = json.loads(res.stdout)
    assert isinstance(schema, dict)
    assert "properties" in schema or "$defs" in schema or "definitions" in schema


def test_style_check_pencil():
    res = npr("style", "check", "styles/pencil.yaml", cwd=REPO)
    assert res.exit_code == 0, res.stderr
    assert "ok" in res.stdout


def test_style_show_pencil():
    res = npr("style", "show", "pencil", check=True)
    assert "line_sets" in res.stdout


def test_closed_mesh_boundary_only_renders_empty(tmp_path):
    """A closed sphere has no boundary: `--lines boundary` is an empty drawing, not a crash."""
    model = write_obj(tmp_path / "ball.obj", trimesh_parts(icosphere(2)))
    js, svg = tmp_path / "o.json", tmp_path / "o.svg"
    res = npr("render", model, "-o", js, "-o", svg, "--lines", "boundary", "--size", "200x200")
    assert "Traceback" not in res.stderr, res.stderr[-600:]
    assert res.exit_code == 0, res.stderr[-600:]
    assert json.loads(js.read_text())["strokes"] == []


@pytest.mark.parametrize("name,mesh", [
    ("tetrahedron", lambda: trimesh.Trimesh(
        [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])),
    ("cube", lambda: trimesh.creation.box()),
])
def test_tiny_polyhedra_render(tmp_path, name, mesh):
    """Tiny meshes whose every edge is a sharp crease must still render their edges."""
    model = write_obj(tmp_path / f"{name}.obj", trimesh_parts(mesh()))
    js = tmp_path / "o.json"
    res = npr("render", model, "-o", js, "--size", "200x200")
    assert "Traceback" not in res.stderr, res.stderr[-600:]
    assert res.exit_code == 0, res.stderr[-600:]
    strokes = json.loads(js.read_text())["strokes"]
    kinds = {s["type"] for s in strokes if s["qi"] == 0}
    assert kinds & {"crease", "silhouette"}, f"no edge lines drawn, only {kinds}"


def test_npr_models_env(tmp_path, monkeypatch):
    """NPR_MODELS points the suite at another models folder."""
    import importlib

    from tests import support

    monkeypatch.setenv("NPR_MODELS", str(tmp_path))
    try:
        importlib.reload(support)
        assert support.MODELS == tmp_path
    finally:
        monkeypatch.delenv("NPR_MODELS")
        importlib.reload(support)


@pytest.mark.parametrize("view", [(35.0, 20.0), (0.0, 0.0), (-60.0, 40.0)])
def test_perspective_fit_keeps_model_inside_margin(view):
    """orbit_camera places the eye so every vertex projects inside the margin (5% of 400 px)."""
    from nprcli.camera import orbit_camera
    from nprcli.mesh.load import load_objects
    from nprcli.mesh.mesh import Mesh

    mesh = Mesh.from_objects(load_objects(MODELS / "suzanne.obj"))
    w = h = 400
    cam = orbit_camera(mesh.vertices, w, h, view, 30.0, False, 0.05)
    xy, depth = cam.project(mesh.vertices)
    assert (depth > 0).all()
    lo, hi = 0.05 * w, 0.95 * w
    assert xy.min() >= lo - 0.5 and xy.max() <= hi + 0.5, (view, xy.min(0), xy.max(0))
    # and the fit is tight: some vertex touches the margin
    touch = min(np.abs(xy - lo).min(), np.abs(xy - hi).min())
    assert touch < 1.0, (view, xy.min(0), xy.max(0))
