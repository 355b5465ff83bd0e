"""Fixtures shared by the tests; helpers (paths, running the CLI, small meshes) are in
tests/support.py, imported as ``from tests.support import ...``."""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import pytest

_CHECKOUT = str(Path(__file__).resolve().parents[1])
if _CHECKOUT not in sys.path:  # ``tests.support`` under plain ``pytest`` too (``python -m`` adds the cwd)
    sys.path.insert(0, _CHECKOUT)

from tests.support import DATA, MODELS, icosphere, trimesh_parts, write_obj  # noqa: E402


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


@pytest.fixture
def good(tmp_path) -> Path:
    """A folder of two good models (suzanne.obj, spot.obj): the batch tests' input."""
    d = tmp_path / "good"
    d.mkdir()
    shutil.copy(MODELS / "suzanne.obj", d / "suzanne.obj")
    shutil.copy(MODELS / "spot.obj", d / "spot.obj")
    return d
