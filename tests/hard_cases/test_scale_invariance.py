"""Huge and tiny coordinates: the same two-sphere scene (partial occlusion) scaled by 1e-3 and 1e5
and translated by 1e5, with the camera transformed the same way, gives the same drawing."""

from __future__ import annotations

import numpy as np
import pytest

from nprcli.camera import Camera
from nprcli.mesh.shapes import icosphere

from ._util import UP_Y, assert_finite, hausdorff, mesh_of, render, total_length

EYE, TARGET = np.array([0.4, 0.3, 6.0]), np.array([0.3, 0.0, -1.0])


def _scene(scale, shift, ortho):
    a = icosphere(4, 1.0, (0, 0, 0))
    b = icosphere(4, 0.8, (1.1, 0.4, -2.5))
    parts = [(v * scale + shift, f) for v, f in (a, b)]
    shift = np.asarray(shift, float)
    cam = Camera(EYE * scale + shift, TARGET * scale + shift, UP_Y, 800, 800, fov_deg=35.0, ortho=ortho,
                 ortho_height=5.0 * scale)
    return mesh_of(*parts), cam


CASES = [(1e-3, (0, 0, 0)), (1e5, (0, 0, 0)), (1.0, (1e5, 1e5, 1e5)), (1e-3, (1e5, -1e5, 1e5)),
         (1e5, (1e5, 0, 0))]


@pytest.fixture(scope="module", params=[False, True], ids=["persp", "ortho"])
def reference(request):
    mesh, cam = _scene(1.0, (0, 0, 0), request.param)
    strokes, _ = render(mesh, cam, ("contour",))
    return request.param, strokes


@pytest.mark.parametrize("scale,shift", CASES, ids=[f"x{s:g}+{t[0]:g}" for s, t in CASES])
def test_same_drawing(reference, scale, shift):
    """Expected: contour points within 0.05 px (symmetric Hausdorff) of the unit scene's, for the
    visible and the hidden parts separately, and the same stroke count and QI values."""
    ortho, ref = reference
    mesh, cam = _scene(scale, shift, ortho)
    strokes, _ = render(mesh, cam, ("contour",))
    assert_finite(strokes)
    assert sorted(s.qi for s in strokes) == sorted(s.qi for s in ref)
    for vis in (True, False):
        a = np.concatenate([s.xy for s in strokes if (s.qi == 0) == vis])
        b = np.concatenate([s.xy for s in ref if (s.qi == 0) == vis])
        assert hausdorff(a, b) <= 0.05, (vis, hausdorff(a, b))
    ref_hidden = total_length(ref, lambda s: s.qi > 0)
    assert ref_hidden > 50  # premise: partial occlusion
    assert abs(total_length(strokes, lambda s: s.qi > 0) - ref_hidden) < 0.1
