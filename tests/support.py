"""Helpers shared by the tests: paths, running the CLI, building small meshes.

Import them as ``from tests.support import ...`` (tests/conftest.py puts the checkout on
``sys.path``, so this works under plain ``pytest`` as well as ``python -m pytest``). Fixtures
live in tests/conftest.py.

The CLI runs in process (:func:`npr`, click's runner on ``nprcli.cli.main``) unless a test needs
a process of its own: the installed ``npr`` script's exit code and streams, determinism across
separate runs, worker pools (:func:`npr_process`).
"""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
TESTS = Path(__file__).resolve().parent
DATA = TESTS / "data"
MODELS = Path(os.environ.get("NPR_MODELS") or REPO.parent / "shared" / "models")


# ------------------------------------------------------------------------- the CLI in process

def _print_warning(message, category, filename, lineno, file=None, line=None):
    sys.stderr.write(warnings.formatwarning(message, category, filename, lineno, line))


@contextlib.contextmanager
def _warnings_as_a_fresh_process():
    """Warnings raised during the call go to (the runner's) stderr, filtered as in a new
    ``npr`` process (Python's default filters, each warning shown once), where a subprocess
    would have printed them; pytest would otherwise collect them and leave stderr empty."""
    with warnings.catch_warnings():
        warnings.resetwarnings()
        for category in (DeprecationWarning, PendingDeprecationWarning, ImportWarning, ResourceWarning):
            warnings.filterwarnings("ignore", category=category)
        warnings.showwarning = _print_warning
        yield


@contextlib.contextmanager
def _cwd(path):
    if path is None:
        yield
        return
    old = os.getcwd()
    os.chdir(path)
    try:
        yield
    finally:
        os.chdir(old)


def npr(*args, check=False, cwd=None, env=None, command=None):
    """Run ``npr ARGS`` in process through click's runner; returns click's ``Result``
    (``exit_code``, ``stdout``, ``stderr``, ``output``).

    Errors are reported by the CLI itself (one ``npr: error:`` line and exit 2, internal errors
    exit 70), as in the installed script; anything escaping that propagates
    (``catch_exceptions=False``). Output is captured at the file-descriptor level too (what C
    extensions print), warnings as a new process would print them. ``cwd`` changes the working
    directory for the call only, ``env`` sets environment variables for the call only.
    ``command`` runs another click command instead of the ``npr`` group (``npr edges`` as a
    program of its own)."""
    from click.testing import CliRunner

    from nprcli.cli import main

    runner = CliRunner(capture="fd")
    with _cwd(cwd), _warnings_as_a_fresh_process():
        res = runner.invoke(command or main, [str(a) for a in args], env=env, catch_exceptions=False)
    if check and res.exit_code != 0:
        raise AssertionError(f"npr {' '.join(map(str, args))} failed ({res.exit_code}):\n"
                             f"{res.stdout}\n{res.stderr}")
    return res


def npr_json(model, *args, tmp_path: Path, name="out.json") -> dict:
    """Render MODEL to JSON through the CLI (in process) and return the parsed document."""
    out = tmp_path / name
    npr("render", model, "-o", out, *args, check=True)
    return json.loads(out.read_text())


# ------------------------------------------------------------------- the installed script

def npr_command() -> list[str]:
    """The installed ``npr`` script beside this Python, else ``python -m nprcli.cli``."""
    script = Path(sys.executable).parent / "npr"
    if script.exists():
        return [str(script)]
    return [sys.executable, "-m", "nprcli.cli"]


def npr_process(*args, cwd=None, check=False, timeout=120, env=None) -> subprocess.CompletedProcess:
    """Run ``npr ARGS`` in a subprocess (text mode, cwd the checkout unless given); for tests
    that need the real script or a process of their own."""
    cmd = npr_command() + [str(a) for a in args]
    proc = subprocess.run(cmd, cwd=cwd or REPO, capture_output=True, text=True, timeout=timeout, env=env)
    if check and proc.returncode != 0:
        raise AssertionError(f"npr {' '.join(map(str, args))} failed ({proc.returncode}):\n"
                             f"{proc.stdout}\n{proc.stderr}")
    return proc


def exit_code(res) -> int:
    """The exit code of an in-process ``Result`` or a ``CompletedProcess``."""
    return res.returncode if isinstance(res, subprocess.CompletedProcess) else res.exit_code


def assert_one_line_error(res, must_name: str):
    """exit != 0, exactly one stderr line starting 'npr: error:' that names the file, no traceback.
    ``res``: an in-process ``Result`` or a ``CompletedProcess``."""
    assert exit_code(res) != 0, res.stdout
    err = res.stderr
    assert "Traceback" not in err, err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, f"expected one stderr line, got:\n{err}"
    assert lines[0].startswith("npr: error:"), err
    assert must_name in lines[0], f"{must_name!r} not named in {lines[0]!r}"


# ------------------------------------------------------------------------------ small meshes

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
    from nprcli.mesh.load import RawObject
    from nprcli.mesh.mesh import Mesh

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
