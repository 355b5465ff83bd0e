"""A mesh's caches, once released after its last view, are remade equal on demand, and a
render that releases them draws exactly what one that keeps them draws."""

import numpy as np

import nprcli
from nprcli.mesh.mesh import Mesh
from nprcli.pipeline import Features, Pipeline
from tests.support import MODELS


def test_released_arrays_come_back_equal():
    mesh = nprcli.load(MODELS / "stanford-bunny.obj")
    before = {name: getattr(mesh, name) for name in ("edges", "face_edges", "edge_cos_dihedral", "face_normals")}
    cn = mesh.corner_normals(np.flatnonzero(mesh.edge_cos_dihedral < 0.5))
    mesh.derived.corner_normals["k"] = cn
    freed = mesh.release_caches()
    assert freed > 0 and not mesh.derived.corner_normals
    assert not any(name in mesh.__dict__ for name in Mesh.RELEASABLE)
    for name, value in before.items():
        np.testing.assert_array_equal(getattr(mesh, name), value)


def _strokes(last_view: bool):
    mesh = nprcli.load(MODELS / "stanford-bunny.obj")
    camera = nprcli.render(mesh, view=(30.0, 20.0), size=(600, 600)).camera   # the CLI's framing
    mesh = nprcli.load(MODELS / "stanford-bunny.obj")   # fresh: nothing kept from that render
    pipe = Pipeline(mesh, camera, Features(types=("contour", "boundary", "crease"), hidden_needed=True,
                             refine_tolerance=0.25),
                    last_view=last_view)
    return pipe, [(s.kind, s.qi, s.xy.tobytes()) for s in pipe.strokes]


def test_release_does_not_change_the_drawing():
    kept_pipe, kept = _strokes(False)
    released_pipe, released = _strokes(True)
    assert released_pipe.surface is not released_pipe.mesh   # refinement made a copy: caches went
    assert released_pipe.stats.as_dict()["counts"].get("mesh_cache_bytes_released", 0) > 0
    assert "mesh_cache_bytes_released" not in kept_pipe.stats.as_dict()["counts"]
    assert released == kept
