"""Non-generic views of a torus (R=1, r=0.4, 96x48): exactly side-on (elevation 0) and exactly
top-down (90 degrees, up = +y since +z is the view axis)."""

from __future__ import annotations

import numpy as np
import pytest

from nprcli.camera import Camera
from nprcli.mesh.shapes import torus
from nprcli.visibility.elementary import self_radius
from nprcli.visibility.raycast import RayCaster

from ._util import UP_Y, UP_Z, assert_finite, mesh_of, render, resample, torus_hidden

R, r = 1.0, 0.4
SAG = 1 - np.cos(np.pi / 48)  # relative chord sag of the 48-gon tube section


@pytest.fixture(scope="module")
def torus_mesh():
    return mesh_of(torus(R, r, 96, 48))


SIDE = {
    "ortho": Camera(np.array([5.0, 0, 0]), np.zeros(3), UP_Z, 400, 400, ortho=True, ortho_height=4.0),
    "persp": Camera(np.array([5.0, 0, 0]), np.zeros(3), UP_Z, 400, 400, fov_deg=40.0),
}


def test_side_on_ortho_outline(torus_mesh):
    """Side-on, orthographic (100 px per unit): the top and bottom circles z = ±r project exactly
    onto the lines v = 160 and v = 240 (their near and far halves coincide). Expected: the
    visible contour spans exactly the stadium [60, 340] x [160, 240] px, and each line (u in
    [100, 300], between the tube circles' tops) is covered by visible ink and drawn once, no NaN."""
    strokes, _ = render(torus_mesh, SIDE["ortho"], ("contour",))
    assert_finite(strokes)
    vis = np.concatenate([s.xy for s in strokes if s.qi == 0])
    assert np.allclose(vis.min(0), [60.0, 160.0], atol=0.5) and np.allclose(vis.max(0), [340.0, 240.0], atol=0.5)
    for v in (160.0, 240.0):
        iv = []
        for s in strokes:
            if s.qi != 0:
                continue
            a, b = s.xy[:-1], s.xy[1:]
            flat = (np.abs(a[:, 1] - v) < 0.5) & (np.abs(b[:, 1] - v) < 0.5)
            flat &= (np.minimum(a[:, 0], b[:, 0]) >= 100.0) & (np.maximum(a[:, 0], b[:, 0]) <= 300.0)
            iv += [(min(x0, x1), max(x0, x1)) for x0, x1 in zip(a[flat, 0], b[flat, 0])]
        ink = sum(b - a for a, b in iv)
        covered, end = 0.0, -np.inf
        for a, b in sorted(iv):
            if b > end:
                covered += b - max(a, end)
                end = b
        assert covered > 198.0, (v, covered)   # the whole line u in [100, 300] is drawn (a 1 px tie gap allowed)
        assert ink - covered < 3.0, (v, ink, covered)  # ... once (up to a few px at the exact tie)


@pytest.mark.parametrize("kind", ["ortho", "persp"])
def test_side_on_visibility_matches_analytic(torus_mesh, kind):
    """Side-on: contour away from the coincident top/bottom lines (|z| < 0.95 r) labelled
    hidden iff the analytic line of sight enters the solid torus. Expected mislabelled < 2%.
    (The inner halves of the tube circles at y = ±R are seen through the near part of the tube:
    the line of sight runs inside the solid and touches the surface from inside: QI 1.)"""
    cam = SIDE[kind]
    strokes, _ = render(torus_mesh, cam, ("contour",))
    assert_finite(strokes)
    pts, w, hid = [], [], []
    for s in strokes:
        q, ww = resample(s, 0.5)
        pts.append(q), w.append(ww), hid.append(np.full(len(ww), s.qi > 0))
    pts, w, hid = np.concatenate(pts), np.concatenate(w), np.concatenate(hid)
    off_lines = np.abs(pts[:, 2]) < 0.95 * r
    # grazing lines of sight are ambiguous on a 48-gon tube: hidden for sure if they enter the
    # tube shrunk by 1%, visible for sure if they miss the tube grown by 1%
    sure_hidden = torus_hidden(cam, pts, R, r, occluder_r=0.99 * r)
    maybe_hidden = torus_hidden(cam, pts, R, r, occluder_r=1.01 * r, leave=0.03)
    assert sure_hidden[off_lines].any() and (~maybe_hidden[off_lines]).any()  # premise
    bad = ((hid & ~maybe_hidden) | (~hid & sure_hidden)) & off_lines
    share = w[bad].sum() / w[off_lines].sum()
    assert share < 0.02, (f"{w[bad].sum():.1f} px of {w[off_lines].sum():.1f} px mislabelled; "
                          f"e.g. world points {np.round(pts[bad][::max(1, bad.sum() // 6)], 3).tolist()} "
                          f"(pipeline hidden={hid[bad][::max(1, bad.sum() // 6)].tolist()})")


@pytest.mark.parametrize("kind", ["ortho", "persp"])
def test_side_on_strokes_agree_with_own_rays(torus_mesh, kind):
    """Self-consistency: a stroke's QI is decided by one ray per elementary segment; the same
    ray caster (same exclusions as the pipeline) asked at every point of a QI-0 stroke must say
    visible there too (except within 2 px of the stroke's ends and of tangential contacts)."""
    cam = SIDE[kind]
    strokes, pipe = render(torus_mesh, cam, ("contour",))
    caster = RayCaster(pipe.surface)
    wrong = []
    for s in strokes:
        if s.qi != 0 or len(s.xy) < 3:
            continue
        seg = np.hypot(*np.diff(s.xy, axis=0).T)
        cs = np.concatenate([[0.0], np.cumsum(seg)])
        inner = (cs > 2.0) & (cs < cs[-1] - 2.0)
        if s.closed:
            inner[:] = True
        ex = pipe.surface.faces[s.face[inner]]
        q = caster.count_occluders(s.xyz[inner], ex, cam, sheet_radius=self_radius(pipe.surface, ex),
                                   sheet_face=s.face[inner])
        wrong += [tuple(np.round(p, 3)) for p in s.xyz[inner][q > 0]]
    assert not wrong, f"{len(wrong)} points of visible strokes have QI > 0 by the pipeline's own rays: {wrong[:8]}"


def test_top_down_ortho(torus_mesh):
    """Top-down orthographic: two visible closed circles, radius (R + r) * 100 = 140 px and
    (R - r) * 100 = 60 px about the image centre (within the 96-gon's sag)."""
    cam = Camera(np.array([0, 0, 5.0]), np.zeros(3), UP_Y, 400, 400, ortho=True, ortho_height=4.0)
    strokes, _ = render(torus_mesh, cam, ("contour",))
    assert_finite(strokes)
    assert len(strokes) == 2 and all(s.closed and s.qi == 0 for s in strokes)
    radii = sorted(np.hypot(*(s.xy - 200.0).T).mean() for s in strokes)
    for got, want in zip(radii, (60.0, 140.0)):
        assert want * np.cos(np.pi / 96) - 0.01 <= got <= want + 0.01
    for s in strokes:
        rad = np.hypot(*(s.xy - 200.0).T)
        assert np.ptp(rad) < 0.01 + 140.0 * (1 - np.cos(np.pi / 96))


def test_top_down_perspective(torus_mesh):
    """Top-down perspective from (0, 0, 5): two visible closed concentric loops; the outer one
    is the image of the outer equator's contour, the inner the hole's rim; radii between the
    images of the tube's extreme circles."""
    f = 200.0 / np.tan(np.radians(20.0))
    cam = Camera(np.array([0, 0, 5.0]), np.zeros(3), UP_Y, 400, 400, fov_deg=40.0)
    strokes, _ = render(torus_mesh, cam, ("contour",))
    assert_finite(strokes)
    assert len(strokes) == 2 and all(s.closed and s.qi == 0 for s in strokes)
    (inner, outer) = sorted(strokes, key=lambda s: np.hypot(*(s.xy - 200.0).T).mean())
    ri, ro = np.hypot(*(inner.xy - 200.0).T), np.hypot(*(outer.xy - 200.0).T)
    assert np.ptp(ri) < 0.5 and np.ptp(ro) < 0.5
    # outer contour radius lies between the images of the ring (R + r) at depth 5 and 5 - r
    assert f * (R + r) / 5.0 - 0.5 < ro.mean() < f * (R + r) / (5.0 - r) + 0.5
    assert f * (R - r) / 5.0 - 0.5 < ri.mean() < f * (R - r) / (5.0 - r) + 0.5
