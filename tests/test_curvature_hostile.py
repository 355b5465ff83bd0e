"""Suggestive contours, ridges and valleys (the lines drawn from curvature, carried to a
refinement) on hostile meshes: a lone triangle, a flat square, a non-manifold fan, degenerate
faces, a sphere squashed flat, parts of very different sizes, huge and tiny coordinates, at a
small and a big image (more refinement). Every render succeeds with finite numbers only, and
the drawing does not depend on the model's scale."""

import numpy as np
import pytest

import nprcli
from nprcli.mesh.shapes import as_mesh, icosphere

CURVATURE_LINES = {"line_sets": [{"name": "c", "select": {"types": ["ridge", "valley", "suggestive", "contour"]}}]}


def _sphere(scale=1.0):
    v, f = icosphere(3, 1.0)
    return v * scale, f


def _cases():
    v, f = _sphere()
    return {
        "triangle": (np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]]), np.array([[0, 1, 2]])),
        "square": (np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0.0]]), np.array([[0, 1, 2], [0, 2, 3]])),
        "fan": (np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1.0]]),
                np.array([[0, 1, 2], [0, 1, 3], [0, 1, 4]])),
        "degenerate": (v, np.vstack([f, [[0, 0, 1], [5, 6, 5]]])),
        "squashed": (v * [1, 1, 1e-9], f),
        "big and small": (np.vstack([v, v * 0.01 + [3, 0, 0]]), np.vstack([f, f + len(v)])),
    }


def _render(mesh_vf, style, size):
    d = nprcli.render(as_mesh(mesh_vf), style=style, size=(size, size))
    return d.to_svg().decode()


@pytest.mark.parametrize("style", ["pencil", "curvature-lines"])
@pytest.mark.parametrize("name", list(_cases()))
def test_curvature_lines_on_hostile_meshes(name, style):
    st = CURVATURE_LINES if style == "curvature-lines" else style
    for size in (300, 2000):
        svg = _render(_cases()[name], st, size)
        assert "nan" not in svg.lower() and "inf" not in svg.lower()
        assert svg.startswith("<?xml") or svg.lstrip().startswith("<svg")


def test_curvature_lines_do_not_depend_on_the_scale(tmp_path):
    """Spot's suggestive lines, ridges, valleys and contours at 1, 1e8 and 1e-8: the same
    drawing, every line within 0.05 px (curvature scales as 1 / size, its thresholds with it)."""
    from nprcli.mesh.load import load_objects
    from nprcli.testing import assert_drawings_match
    from tests.support import MODELS
    spot = load_objects(MODELS / "spot.obj")[0]
    first = nprcli.render(as_mesh((spot.vertices, spot.faces)), style=CURVATURE_LINES, size=(600, 600))
    assert {"suggestive", "ridge", "valley"} <= {s["type"] for s in first.to_json()["strokes"]}
    unit = tmp_path / "unit.svg"
    unit.write_bytes(first.to_svg())
    for scale in (1e8, 1e-8):
        d = nprcli.render(as_mesh((spot.vertices * scale, spot.faces)), style=CURVATURE_LINES, size=(600, 600))
        assert_drawings_match(d, unit, 0.05)
