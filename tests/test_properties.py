"""Property tests (hypothesis): the drawing is invariant under rigid/scale transforms of scene and
camera together and under vertex/face permutations; random dirty meshes never give NaN, a crash
or an unbounded point."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings, strategies as st

from nprcli.camera import Camera
from nprcli.mesh.load import RawObject
from nprcli.mesh.mesh import Mesh
from nprcli.mesh.shapes import icosphere, torus
from nprcli.pipeline import Features, Pipeline

SETTINGS = dict(deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
W = H = 400

SHAPES = {
    "icosphere": icosphere(3),
    "torus": torus(1.0, 0.4, 48, 24),
}


def _mesh(v, f):
    return Mesh.from_objects([RawObject("m", np.asarray(v, float), np.asarray(f, np.int64))])


def _strokes(mesh, cam, types=("contour",)):
    return Pipeline(mesh, cam, Features(types=types, hidden_needed=True)).strokes


def _points(strokes):
    """The drawing as polylines (a list of (N, 2)); compared as curves, not as vertex sets (an
    exactly-on-the-contour vertex may be passed through or cut across, same curve)."""
    return [s.xy for s in strokes if s.kind == "contour" and len(s.xy) > 1]


def _to_curves(p, lines):
    """Max distance from points p (P, 2) to the nearest segment of the polylines."""
    a = np.concatenate([l[:-1] for l in lines])
    b = np.concatenate([l[1:] for l in lines])
    ab = b - a
    ll = np.maximum((ab * ab).sum(1), 1e-300)
    t = np.clip(((p[:, None] - a[None]) * ab[None]).sum(-1) / ll[None], 0, 1)
    return float(np.linalg.norm(p[:, None] - (a[None] + t[..., None] * ab[None]), axis=-1).min(axis=1).max())


def _hausdorff(a, b):
    """Symmetric Hausdorff distance between two drawings (lists of polylines), as curves."""
    if len(a) == 0 and len(b) == 0:
        return 0.0
    if len(a) == 0 or len(b) == 0:
        return np.inf
    return max(_to_curves(np.concatenate(a), b), _to_curves(np.concatenate(b), a))


def _camera(az, el, dist, ortho, offset=np.zeros(3), scale=1.0):
    a, e = np.radians(az), np.radians(el)
    d = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
    up = np.array([0.0, 0.0, 1.0]) if abs(el) < 80 else np.array([0.0, 1.0, 0.0])
    return Camera(offset + scale * dist * d, offset + np.zeros(3), up, W, H, fov_deg=35.0, ortho=ortho,
                  ortho_height=3.5 * scale)


views = st.tuples(st.floats(0, 360), st.floats(-70, 70), st.floats(3.5, 8.0), st.booleans())


@settings(max_examples=12, **SETTINGS)
@given(shape=st.sampled_from(sorted(SHAPES)), view=views,
       shift=st.tuples(*[st.floats(-1e4, 1e4)] * 3), scale=st.sampled_from([1e-3, 0.37, 1.0, 42.0, 1e4]))
def test_translate_and_scale_invariance(shape, view, shift, scale):
    v, f = SHAPES[shape]
    base = _points(_strokes(_mesh(v, f), _camera(*view)))
    shift = np.asarray(shift)
    moved = _points(_strokes(_mesh(v * scale + shift, f), _camera(*view, offset=shift, scale=scale)))
    assert sum(len(l) for l in base) > 10
    assert _hausdorff(base, moved) <= 0.05


@settings(max_examples=12, **SETTINGS)
@given(shape=st.sampled_from(sorted(SHAPES)), view=views, seed=st.integers(0, 2 ** 32 - 1))
def test_permutation_invariance(shape, view, seed):
    """Vertex order, face order and each face's corner rotation do not change the drawing."""
    v, f = SHAPES[shape]
    rng = np.random.default_rng(seed)
    perm = rng.permutation(len(v))
    inv = np.empty_like(perm)
    inv[perm] = np.arange(len(v))
    v2 = v[perm]                       # new vertex i is old vertex perm[i]
    f2 = inv[f][rng.permutation(len(f))]
    rot = rng.integers(0, 3, len(f2))
    f2 = np.stack([np.roll(row, -k) for row, k in zip(f2, rot)])
    cam = _camera(*view)
    base = _points(_strokes(_mesh(v, f), cam))
    got = _points(_strokes(_mesh(v2, f2), cam))
    assert sum(len(l) for l in base) > 10
    assert _hausdorff(base, got) <= 0.05


@st.composite
def random_scenes(draw):
    n = draw(st.integers(3, 30))
    coords = draw(st.lists(st.tuples(*[st.floats(-1, 1, allow_nan=False)] * 3), min_size=n, max_size=n))
    v = np.array(coords, float)
    # duplicated and collinear vertices on purpose
    if draw(st.booleans()):
        v = np.vstack([v, v[:2], 0.5 * (v[0] + v[1])[None]])
    nf = draw(st.integers(1, 40))
    idx = st.integers(0, len(v) - 1)
    faces = draw(st.lists(st.tuples(idx, idx, idx), min_size=nf, max_size=nf))
    f = np.array(faces, np.int64)
    centre = 0.5 * (v.min(0) + v.max(0))
    radius = 0.5 * float(np.linalg.norm(v.max(0) - v.min(0))) or 1.0
    az, el = draw(st.floats(0, 360)), draw(st.floats(-85, 85))
    dist = draw(st.floats(1.05, 6.0)) * radius + 1e-3
    ortho = draw(st.booleans())
    types = draw(st.sampled_from([("contour",), ("contour", "boundary", "crease", "silhouette")]))
    a, e = np.radians(az), np.radians(el)
    d = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
    cam = Camera(centre + dist * d, centre, np.array([0.0, 0.0, 1.0]), W, H, fov_deg=40.0, ortho=ortho,
                 ortho_height=2.5 * radius)
    return v, f, cam, types


@settings(max_examples=60, **SETTINGS)
@given(scene=random_scenes())
def test_random_meshes_never_nan_or_unbounded(scene):
    """Random points and faces (degenerate, duplicate, collinear ones included), camera outside
    the bounding sphere: no exception, every stroke coordinate finite, xy within [-2W, 3W]."""
    v, f, cam, types = scene
    mesh = _mesh(v, f)
    if len(mesh.faces) == 0:  # every face degenerate: nothing to draw (the loader keeps them)
        return
    strokes = Pipeline(mesh, cam, Features(types=types, hidden_needed=True, silhouette=True)).strokes
    for s in strokes:
        assert np.isfinite(s.xy).all() and np.isfinite(s.xyz).all() and np.isfinite(s.depth).all()
        assert (s.xy >= -2 * W).all() and (s.xy <= 3 * W).all()
        assert s.qi >= 0
