"""Image-space edges (Sobel + threshold, traced to sub-pixel polylines): the lecture's
observations on a sphere, a cube and a textured plane."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from nprcli.bench.scenes import _point_segment_distance, sphere_scene
from nprcli.camera import orbit_camera
from nprcli.lines.image_edges import (
    detect_edges,
    headlight_shade,
    image_edge_polylines,
    polylines_to_segments,
    trace_polylines,
)
from nprcli.mesh.shapes import as_mesh
from nprcli.pipeline import Features, Pipeline


def gbuffer(mesh, cam):
    return Pipeline(mesh, cam, Features(types=("contour",))).gbuffer


@pytest.fixture(scope="module")
def sphere():
    mesh, cam, truth = sphere_scene(5)          # 1000 px, radius ~482 px, centred
    return gbuffer(mesh, cam), truth[0]


@pytest.mark.parametrize("mode", ["depth", "normal", "combined"])
def test_sphere_contour_within_one_pixel(sphere, mode):
    gb, truth = sphere
    img, lines = image_edge_polylines(gb, mode)
    assert img.dtype == np.uint8 and img.shape == gb.depth.shape
    long = [l for l in lines if len(l) > 100]
    assert len(long) == 1, [len(l) for l in lines]       # one closed loop
    loop = long[0]
    assert np.allclose(loop[0], loop[-1])
    c = np.array([500.0, 500.0])
    radius = np.linalg.norm(truth[0] - c)
    err = np.abs(np.linalg.norm(np.concatenate(lines) - c, axis=1) - radius)
    assert err.max() < 1.0, err.max()
    assert err.mean() < 0.3
    # it goes all the way round
    ang = np.sort(np.arctan2(*(loop - c).T[::-1]))
    assert np.diff(np.r_[ang, ang[0] + 2 * np.pi]).max() < 0.02


def test_subpixel_beats_pixel_centres(sphere):
    gb, truth = sphere
    _, lines = image_edge_polylines(gb, "depth")
    pts = np.concatenate(lines)
    c = np.array([500.0, 500.0])
    radius = np.linalg.norm(truth[0] - c)
    refined = np.abs(np.linalg.norm(pts - c, axis=1) - radius).mean()
    centres = np.floor(pts) + 0.5
    snapped = np.abs(np.linalg.norm(centres - c, axis=1) - radius).mean()
    assert refined < snapped


# --- a cube in three-quarter view ----------------------------------------------------------
@pytest.fixture(scope="module")
def cube():
    import trimesh

    b = trimesh.creation.box()
    mesh = as_mesh((b.vertices, b.faces))
    cam = orbit_camera(mesh.vertices, 800, 800)    # (35, 20): faces +x, +y, +z visible
    corners = np.array(list(itertools.product([-0.5, 0.5], repeat=3)))
    creases, outline = [], []
    for i, j in itertools.combinations(range(8), 2):
        if (corners[i] != corners[j]).sum() != 1:
            continue
        fixed = np.flatnonzero(corners[i] == corners[j])
        normals = [np.eye(3)[a] * np.sign(corners[i][a]) for a in fixed]
        front = [n @ (cam.eye - 0.5 * n) > 0 for n in normals]
        if all(front):
            creases.append((corners[i], corners[j]))
        elif any(front):
            outline.append((corners[i], corners[j]))
    assert len(creases) == 3 and len(outline) == 6
    return gbuffer(mesh, cam), cam, creases, outline


def coverage(lines, cam, a3, b3, tol=1.5):
    """Fraction of the edge's inner 80% within tol px of some traced polyline."""
    t = np.linspace(0.1, 0.9, 60)[:, None]
    p = cam.project(a3 + t * (b3 - a3))[0]
    a, b = polylines_to_segments(lines)
    if len(a) == 0:
        return 0.0
    return float(np.mean(_point_segment_distance(p, a, b) < tol))


def test_cube_edges_by_mode(cube):
    gb, cam, creases, outline = cube
    got = {}
    for mode in ("color", "depth", "normal", "combined"):
        image = headlight_shade(gb, cam) if mode in ("color", "combined") else None
        _, lines = image_edge_polylines(gb, mode, image=image)
        got[mode] = ([coverage(lines, cam, *e) for e in creases], [coverage(lines, cam, *e) for e in outline])
    # combined finds every visible edge of the cube
    assert min(got["combined"][0] + got["combined"][1]) > 0.95, got["combined"]
    # depth finds the outline (depth jumps) but not the creases (equal depth on both faces)
    assert min(got["depth"][1]) > 0.95, got["depth"]
    assert max(got["depth"][0]) < 0.05, got["depth"]
    # the normal map finds the creases
    assert min(got["normal"][0]) > 0.95, got["normal"]
    # headlight shading differs between the three faces: creases show in colour too
    assert min(got["color"][0]) > 0.95, got["color"]


def test_cube_edges_lie_on_the_true_edges(cube):
    gb, cam, creases, outline = cube
    _, lines = image_edge_polylines(gb, "combined", image=headlight_shade(gb, cam))
    a = np.array([cam.project(e[0])[0] for e in creases + outline])
    b = np.array([cam.project(e[1])[0] for e in creases + outline])
    d = _point_segment_distance(np.concatenate(lines), a, b)
    assert np.quantile(d, 0.98) < 1.0       # corners round off a little
    assert d.max() < 3.0


# --- a textured plane: texture edges fool the plain detector, not depth/normal ------------
def test_checker_texture_fools_plain_detector_only():
    v = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], float)
    mesh = as_mesh((v, np.array([[0, 1, 2], [0, 2, 3]])))
    cam = orbit_camera(mesh.vertices, 600, 600, view=(30, 50), up=(0, 0, 1))
    gb = gbuffer(mesh, cam)
    p = gb.point
    checker = (np.floor(p[..., 0] / 0.25) + np.floor(p[..., 1] / 0.25)) % 2
    textured = np.where(gb.face >= 0, headlight_shade(gb, cam) * (0.25 + 0.75 * checker), 1.0)
    outline = cam.project(v)[0]

    def off_outline(img):
        ii, jj = np.nonzero(img)
        pts = np.stack([jj + 0.5, ii + 0.5], 1)
        return len(pts), float(np.mean(_point_segment_distance(pts, outline, np.roll(outline, -1, 0)) > 3))

    n_plain, frac_plain = off_outline(detect_edges(textured)[0])
    assert frac_plain > 0.5                     # most "edges" are texture
    for mode in ("depth", "normal"):
        n, frac = off_outline(image_edge_polylines(gb, mode)[0])
        assert n > 0.8 * np.hypot(*np.diff(np.vstack([outline, outline[:1]]), axis=0).T).sum()
        assert frac == 0.0, mode
    # the colour channel of a G-buffer is fooled the same way when given the textured image
    assert off_outline(image_edge_polylines(gb, "color", image=textured)[0])[1] > 0.5


# --- the plain detector and the tracer ----------------------------------------------------
def test_detect_edges_antialiased_disc_subpixel():
    h = w = 200
    cx, cy, r = 100.3, 99.6, 60.2
    ss = 8
    yy, xx = np.mgrid[0:h * ss, 0:w * ss]
    inside = np.hypot((xx + 0.5) / ss - cx, (yy + 0.5) / ss - cy) < r
    img = inside.reshape(h, ss, w, ss).mean(axis=(1, 3))     # coverage-antialiased disc
    edge_img, lines = detect_edges((img * 255).astype(np.uint8), threshold=0.2)
    assert edge_img.dtype == np.uint8 and set(np.unique(edge_img)) <= {0, 255}
    assert len(lines) == 1 and np.allclose(lines[0][0], lines[0][-1])
    err = np.abs(np.hypot(lines[0][:, 0] - cx, lines[0][:, 1] - cy) - r)
    assert err.max() < 0.25, err.max()


def test_detect_edges_rgb_and_flat():
    img = np.zeros((40, 50, 3), np.uint8)
    img[:, 25:, 0] = 255                         # a red/black vertical step at x = 25
    _, lines = detect_edges(img, threshold=0.3)
    assert len(lines) == 1
    assert np.allclose(lines[0][:, 0], 25.0, atol=0.05)
    assert detect_edges(np.full((30, 30), 0.5))[1] == []
    with pytest.raises(ValueError):
        detect_edges(np.zeros(10))


def test_trace_junction_and_loop():
    mask = np.zeros((20, 20), bool)
    mask[10, 2:18] = True            # a T: horizontal bar with a stem up from the middle
    mask[3:10, 10] = True
    yy, xx = np.mgrid[0:20, 0:20]
    pts = np.stack([xx + 0.5, yy + 0.5], -1).astype(float)
    lines = trace_polylines(mask, pts)
    assert sorted(len(l) for l in lines) == [8, 8, 9]   # three arms meeting at (10, 10)
    ring = np.zeros((20, 20), bool)
    ring[5, 5:15] = ring[14, 5:15] = ring[5:15, 5] = ring[5:15, 14] = True
    lines = trace_polylines(ring, pts)
    assert len(lines) == 1 and np.allclose(lines[0][0], lines[0][-1]) and len(lines[0]) == 37


# --- npr edges IMAGE -o OUT -----------------------------------------------------------------
def _disc_png(path, size=120, r=40):
    from PIL import Image

    yy, xx = np.mgrid[0:size, 0:size]
    img = np.where(np.hypot(xx + 0.5 - size / 2, yy + 0.5 - size / 2) < r, 30, 220).astype(np.uint8)
    Image.fromarray(np.stack([img] * 3, -1), "RGB").save(path)
    return path


def test_edges_cli_outputs(tmp_path):
    import json

    from click.testing import CliRunner
    from PIL import Image

    from nprcli.cli.edges import edges

    src = _disc_png(tmp_path / "disc.png")
    res = CliRunner().invoke(edges, [str(src), "-o", str(tmp_path / "e.png"), "-o", str(tmp_path / "e.svg"),
                                     "-o", str(tmp_path / "e.json"), "--threshold", "0.2", "--sigma", "1"])
    assert res.exit_code == 0, res.output
    png = np.asarray(Image.open(tmp_path / "e.png"))
    assert png.shape == (120, 120) and png.dtype == np.uint8 and set(np.unique(png)) == {0, 255}
    doc = json.loads((tmp_path / "e.json").read_text())
    assert doc["width"] == 120 and doc["height"] == 120
    assert len(doc["strokes"]) == 1
    s = doc["strokes"][0]
    assert s["type"] == "image-edge" and s["closed"]
    pts = np.array(s["points"])
    assert np.abs(np.hypot(pts[:, 0] - 60, pts[:, 1] - 60) - 40).max() < 1.0
    svg = (tmp_path / "e.svg").read_text()
    assert svg.startswith("<?xml") and "<polygon" in svg and 'viewBox="0 0 120 120"' in svg
    # black on white
    res = CliRunner().invoke(edges, [str(src), "-o", str(tmp_path / "inv.png"), "--invert", "--threshold", "0.2"])
    assert res.exit_code == 0
    inv = np.asarray(Image.open(tmp_path / "inv.png"))
    assert (inv == 255 - png).all()


def _run_edges_subprocess(*args, cwd):
    import subprocess
    import sys

    code = "from nprcli.cli.edges import edges; edges()"
    return subprocess.run([sys.executable, "-c", code, *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, timeout=120)


def test_edges_subprocess(tmp_path):
    import json

    src = _disc_png(tmp_path / "disc.png")
    out = tmp_path / "out.json"
    proc = _run_edges_subprocess(src, "-o", out, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(out.read_text())["strokes"][0]["type"] == "image-edge"


@pytest.mark.parametrize("case", ["missing", "not_image", "bad_ext", "no_folder", "directory"])
def test_edges_errors_one_line(tmp_path, case):
    from nprcli.cli.edges import edges
    from tests.support import assert_one_line_error, npr

    src = _disc_png(tmp_path / "disc.png")
    out, name = tmp_path / "out.png", None
    if case == "missing":
        src = name = tmp_path / "nope.png"
    elif case == "not_image":
        src = name = tmp_path / "text.png"
        src.write_text("hello")
    elif case == "bad_ext":
        out = name = tmp_path / "out.gif"
    elif case == "no_folder":
        out = name = tmp_path / "missing_dir" / "out.png"
    else:
        src = name = tmp_path
    res = npr(src, "-o", out, cwd=tmp_path, command=edges)  # the command as a program of its own
    assert_one_line_error(res, str(name) if case != "no_folder" else "out.png")
    assert not out.exists()
