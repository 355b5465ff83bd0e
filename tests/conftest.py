"""Shared helpers for the end-to-end tests: paths, running the CLI, building small meshes."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
TESTS = Path(__file__).resolve().parent
DATA = TESTS / "data"
MODELS = Path(os.environ.get("NPR_MODELS") or Path(__file__).resolve().parents[2] / "shared" / "models")


def npr_command() -> list[str]:
    script = Path(sys.executable).parent / "npr"
    if script.exists():
        return [str(script)]
    return [sys.executable, "-m", "nprcli.cli"]


def run_npr(*args, cwd=None, check=False, timeout=120) -> subprocess.CompletedProcess:
    """Run ``npr ARGS`` in a subprocess; returns the CompletedProcess (text mode)."""
    cmd = npr_command() + [str(a) for a in args]
    proc = subprocess.run(cmd, cwd=cwd or REPO, capture_output=True, text=True, timeout=timeout)
    if check and proc.returncode != 0:
        raise AssertionError(f"npr {' '.join(map(str, args))} failed ({proc.returncode}):\n"
                             f"{proc.stdout}\n{proc.stderr}")
    return proc


def run_json(model, *args, tmp_path: Path, name="out.json") -> dict:
    """Render MODEL to JSON through the CLI and return the parsed document."""
    out = tmp_path / name
    run_npr("render", model, "-o", out, *args, check=True)
    return json.loads(out.read_text())


def write_obj(path: Path, objects) -> Path:
    """Write [(name, vertices (V,3), faces (F,3) 0-based)] as one OBJ with 'o' groups."""
    lines = []
    base = 0
    for name, v, f in objects:
        lines.append(f"o {name}")
        lines += [f"v {x!r} {y!r} {z!r}" for x, y, z in np.asarray(v, np.float64).tolist()]
        lines += [f"f {a + 1 + base} {b + 1 + base} {c + 1 + base}" for a, b, c in np.asarray(f).tolist()]
        base += len(v)
    path.write_text("\n".join(lines) + "\n")
    return path


def trimesh_parts(*meshes, names=None):
    """[(name, vertices, faces)] from trimesh meshes."""
    names = names or [f"obj{i}" for i in range(len(meshes))]
    return [(n, np.asarray(m.vertices, np.float64), np.asarray(m.faces, np.int64))
            for n, m in zip(names, meshes)]


def make_mesh(*meshes):
    """A nprcli Mesh with one object per trimesh mesh."""
    from nprcli.mesh.mesh import Mesh
    from nprcli.mesh.load import RawObject

    return Mesh.from_objects([RawObject(n, v, f) for n, v, f in trimesh_parts(*meshes)])


def render_strokes(mesh, camera, types=("contour",), **features):
    """All strokes, visible and hidden (hidden_needed=True), and the pipeline."""
    from nprcli.pipeline import Features, Pipeline

    features.setdefault("hidden_needed", True)
    pipe = Pipeline(mesh, camera, Features(types=tuple(types), **features))
    return pipe.strokes, pipe


def icosphere(subdivisions=4, radius=1.0, centre=(0.0, 0.0, 0.0)):
    import trimesh

    s = trimesh.creation.icosphere(subdivisions=subdivisions, radius=radius)
    s.apply_translation(centre)
    return s


def stroke_length(xy: np.ndarray) -> float:
    return float(np.hypot(*np.diff(xy, axis=0).T).sum()) if len(xy) > 1 else 0.0


def assert_one_line_error(proc, must_name: str):
    """exit != 0, exactly one stderr line starting 'npr: error:' that names the file, no traceback."""
    assert proc.returncode != 0, proc.stdout
    err = proc.stderr
    assert "Traceback" not in err, err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, f"expected one stderr line, got:\n{err}"
    assert lines[0].startswith("npr: error:"), err
    assert must_name in lines[0], f"{must_name!r} not named in {lines[0]!r}"


@pytest.fixture(scope="session")
def sphere_obj(tmp_path_factory) -> Path:
    """Unit icosphere (subdivisions=5) at the origin, as an OBJ file."""
    path = tmp_path_factory.mktemp("meshes") / "sphere.obj"
    return write_obj(path, trimesh_parts(icosphere(5), names=["sphere"]))


@pytest.fixture(scope="session")
def small_sphere_obj(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("meshes") / "small_sphere.obj"
    return write_obj(path, trimesh_parts(icosphere(3), names=["sphere"]))


@pytest.fixture(scope="session")
def suzanne_obj() -> Path:
    p = DATA / "suzanne.obj"
    assert p.exists(), f"missing test data {p}"
    return p
