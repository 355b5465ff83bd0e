"""Hostile and unusual input through the CLI: every case ends in a correct result or in one
line ``npr: error: WHAT: PROBLEM`` with exit 2; never an internal error, a traceback, a hang or
a memory blow-up. Cases that are about memory also run in a process of their own under a 3 GB
address-space limit, and their peak memory is bounded."""

from __future__ import annotations

import json
import re
import struct
import subprocess
import sys
import zlib

import numpy as np
import pytest

from tests.support import assert_one_line_error, icosphere, npr, trimesh_parts, write_obj

PRECIOUS = b"previous output, must survive\n"
CUBE = ("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n"
        "f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n")
LIMIT_AS = 3 * 2**30


def _error(res, must_name: str, *phrases: str) -> str:
    """The one error line, after checking exit 2, one line naming the file and the phrases."""
    assert_one_line_error(res, must_name)
    assert res.exit_code == 2, res.stderr
    line = res.stderr.strip()
    for phrase in phrases:
        assert phrase in line, line
    return line


@pytest.fixture
def cube(tmp_path):
    path = tmp_path / "cube.obj"
    path.write_text(CUBE)
    return path


def _precious(*paths):
    for p in paths:
        p.write_bytes(PRECIOUS)


def _untouched(*paths):
    for p in paths:
        assert p.read_bytes() == PRECIOUS, p


def _limited(args, tmp_path) -> tuple[subprocess.CompletedProcess, int]:
    """``npr ARGS`` in a child process under a 3 GB address-space limit: (the process, its
    peak resident memory in bytes, which the child reports as it exits). The peak is the
    child's own (VmHWM): ru_maxrss would carry the forking test process's size over exec."""
    peak_file = tmp_path / "peak.txt"
    code = ("import atexit, re, resource, sys\n"
            f"resource.setrlimit(resource.RLIMIT_AS, ({LIMIT_AS}, {LIMIT_AS}))\n"
            "peak = sys.argv.pop(1)\n"
            "def _hwm():\n"
            "    kb = re.search(r'VmHWM:\\s+(\\d+)', open('/proc/self/status').read()).group(1)\n"
            "    open(peak, 'w').write(kb)\n"
            "atexit.register(_hwm)\n"
            "sys.argv[0] = 'npr'\n"
            "from nprcli.cli import main\n"
            "main()\n")
    proc = subprocess.run([sys.executable, "-c", code, str(peak_file), *map(str, args)], capture_output=True,
                          text=True, timeout=300)
    return proc, int(peak_file.read_text()) * 1024   # VmHWM is in kB


# ------------------------------------------------------------------------------------ styles

def _laughs(levels=9, width=9) -> str:
    text = "a0: &a0 [" + ", ".join(["lol"] * width) + "]\n"
    for i in range(1, levels):
        text += f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * width) + "]\n"
    return text


def test_billion_laughs_style_check(tmp_path):
    style = tmp_path / "laughs.yaml"
    style.write_text(_laughs())
    line = _error(npr("style", "check", style), "laughs.yaml", "aliases expand to more than")
    assert re.search(r"laughs\.yaml:\d+:\d+: a5\[0\]\[", line), line   # where, and the key path


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="RLIMIT_AS and /proc")
def test_billion_laughs_memory(tmp_path, cube):
    style = tmp_path / "laughs.yaml"
    style.write_text(_laughs())
    out = tmp_path / "out.svg"
    _precious(out)
    proc, peak = _limited(["render", cube, "-o", out, "--style", style], tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.startswith("npr: error:") and "aliases expand" in proc.stderr, proc.stderr
    assert peak < 500 * 2**20, peak
    _untouched(out)


def test_style_nested_5000_deep(tmp_path):
    style = tmp_path / "deep.yaml"
    style.write_text("line_sets: " + "{a: " * 5000 + "1" + "}" * 5000 + "\n")
    _error(npr("style", "check", style), "deep.yaml", "nested deeper than 64 levels", "deep.yaml:1:")
    block = tmp_path / "block.yaml"
    block.write_text("".join("  " * i + "a:\n" for i in range(200)) + "  " * 200 + "1\n")
    _error(npr("style", "check", block), "block.yaml", "nested deeper than 64 levels", "block.yaml:65:")


def test_style_aliases_nest_deeper_than_allowed(tmp_path):
    style = tmp_path / "nest.yaml"
    style.write_text("a: &a " + "[" * 40 + "]" * 40 + "\nb: " + "[" * 40 + "*a" + "]" * 40 + "\n")
    _error(npr("style", "check", style), "nest.yaml", "aliases nest deeper than 64 levels", "b[0]")


@pytest.mark.parametrize("text, phrase", [
    ("name: 2001-13-45\n", "bad timestamp '2001-13-45'"),
    ("name: !!float abc\n", "bad float 'abc'"),
    ("name: !!int '0x'\n", "bad int '0x'"),
    ("seed: " + "1" * 5000 + "\n", "bad int '1111"),
])
def test_style_bad_scalars(tmp_path, text, phrase):
    style = tmp_path / "scalars.yaml"
    style.write_text(text)
    line = _error(npr("style", "check", style), "scalars.yaml:1:", phrase)
    assert len(line) < 300


def test_style_check_on_binary_and_mesh_files(tmp_path):
    binary = tmp_path / "noise.yaml"
    binary.write_bytes(bytes(np.random.default_rng(1).integers(0, 256, 300_000, dtype=np.uint8)))
    line = _error(npr("style", "check", binary), "noise.yaml", "not a style file")
    assert len(line) < 200, line
    mesh = tmp_path / "mesh.obj"
    write_obj(mesh, trimesh_parts(icosphere(4)))
    assert mesh.stat().st_size > 100_000
    line = _error(npr("style", "check", mesh), "mesh.obj", "expected a mapping", "characters)")
    assert len(line) < 250, line
    res = npr("render", mesh, "-o", tmp_path / "x.svg", "--style", mesh)
    assert len(_error(res, "mesh.obj")) < 250


def test_style_long_values_are_quoted_short(tmp_path):
    style = tmp_path / "long.yaml"
    style.write_text("line_sets:\n  - color: '" + "z" * 100_000 + "'\n")
    line = _error(npr("style", "check", style), "long.yaml", "bad colour", "(100000 characters)")
    assert len(line) < 300, line
    style.write_text("line_sets:\n  - " + "k" * 1000 + ": 1\n")
    line = _error(npr("style", "check", style), "long.yaml", "unknown key", "(1000 characters)")
    assert len(line) < 300, line


@pytest.mark.parametrize("text, phrase", [
    ("line_sets: [{thickness: 1.0e+12}]", "line_sets[0].thickness: must be <= 1000"),
    ("line_sets: [{dash: {dash: 1.0e-9}}]", "dash.dash: must be >= 0.1"),
    ("line_sets: [{stroke_shape: {max_edge: 1.0e-9}}]", "max_edge: must be >= 0.1"),
    ("line_sets: [{jitter: {wavelength: 1.0e-9}}]", "wavelength: must be >= 0.1"),
    ("line_sets: [{pressure: {shape: custom, points: [[0, 1.0e+300], [1, 0]]}}]", "must be <= 100"),
    ("plotter: {enabled: true, pen_width: 1.0e-9}", "pen_width: must be >= 0.01"),
    ("fills: [{type: stipple, spacing: 0.001}]", "fills[0].spacing: must be >= 0.1"),
    ("fills: [{type: hatch, max_piece: 0.0001}]", "max_piece: must be >= 0.1"),
    ("sections: [[0, 0, 0, 1.0e+300, 0, 1]]", "must be between -1e+150 and 1e+150"),
    ("seed: 100000000000000000000000", "seed: must be between"),
])
def test_style_values_that_only_make_work(tmp_path, cube, text, phrase):
    style = tmp_path / "work.yaml"
    style.write_text(text + "\n")
    out = tmp_path / "x.png"
    _precious(out)
    _error(npr("render", cube, "--style", style, "-o", out, "--size", "64x64"), "work.yaml:1:", phrase)
    _untouched(out)


def test_fill_memory_grows_with_marks(tmp_path, cube):
    """A hatch whose marks outgrow memory is refused before it runs (its length, not the image)."""
    style = tmp_path / "long.yaml"
    style.write_text("fills: [{type: hatch, length: 1000}]\n")
    res = npr("render", cube, "--style", style, "-o", tmp_path / "x.svg", "--size", "300x300",
              env={"NPR_MEMORY_LIMIT": "2G"})
    _error(res, "x.svg", "a 300x300 G-buffer needs ~")


# ------------------------------------------------------------------------ image and page size

def test_png_size_refused_before_allocating(tmp_path, cube):
    out = tmp_path / "x.png"
    _precious(out)
    res = npr("render", cube, "--size", "32768x32768", "-o", out, env={"NPR_MEMORY_LIMIT": "2G"})
    _error(res, "x.png", "a 32768x32768 PNG needs ~", "the limit is")
    _untouched(out)


def test_page_size_from_style_refused(tmp_path, cube):
    style = tmp_path / "big.yaml"
    style.write_text("page: {size: [30000, 20000]}\nfills: [{type: toon}]\n")
    svg = tmp_path / "x.svg"
    _precious(svg)
    res = npr("render", cube, "--style", style, "-o", svg, env={"NPR_MEMORY_LIMIT": "2G"})
    _error(res, "x.svg", "a 30000x20000 G-buffer needs ~", "the limit is 2 GiB (NPR_MEMORY_LIMIT)")
    _untouched(svg)
    style.write_text("page: {size: [60000, 40000]}\n")
    _error(npr("render", cube, "--style", style, "-o", svg), "big.yaml:1:", "page.size[0]: must be <= 32768")


def test_huge_svg_without_per_pixel_work_is_drawn(tmp_path, cube):
    out = tmp_path / "x.svg"
    npr("render", cube, "--size", "32768x32768", "-o", out, env={"NPR_MEMORY_LIMIT": "2G"}, check=True)
    assert b'viewBox="0 0 32768 32768"' in out.read_bytes()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="RLIMIT_AS")
@pytest.mark.parametrize("args, phrase", [
    (["--size", "32768x32768", "-o", "x.png"], "a 32768x32768 PNG needs"),
    (["--size", "32768x32768", "-o", "x.svg", "--style", "toon"], "a 32768x32768 G-buffer needs"),
])
def test_image_size_under_3gb(tmp_path, cube, args, phrase):
    args = [str(tmp_path / a) if a.startswith("x.") else a for a in args]
    proc, peak = _limited(["render", cube, *args], tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.count("\n") == 1 and phrase in proc.stderr, proc.stderr
    assert "address-space limit" in proc.stderr
    assert peak < 500 * 2**20, peak


def _png(width: int, height: int, rows: bool = True) -> bytes:
    """A grey PNG of that size, all black: every row compressed (a few hundred KB), or only
    the first (a header that claims the size, for checks made before decoding)."""
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
    z = zlib.compressobj(9)
    row = b"\0" * (width + 1)
    data = b"".join(z.compress(row) for _ in range(height if rows else 1)) + z.flush()
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0))
            + chunk(b"IDAT", data) + chunk(b"IEND", b""))


@pytest.fixture(scope="module")
def big_pngs(tmp_path_factory):
    d = tmp_path_factory.mktemp("png")
    (d / "big13k.png").write_bytes(_png(13000, 13000))
    (d / "big60k.png").write_bytes(_png(60000, 60000, rows=False))
    return d


@pytest.mark.parametrize("name, size", [("big13k.png", "13000x13000"), ("big60k.png", "60000x60000")])
def test_edges_on_huge_png(tmp_path, big_pngs, name, size):
    assert (big_pngs / "big13k.png").stat().st_size < 300_000
    out = tmp_path / "e.svg"
    _precious(out)
    res = npr("edges", big_pngs / name, "-o", out, env={"NPR_MEMORY_LIMIT": "2G"})
    _error(res, name, f"a {size} image needs ~", "the limit is")
    _untouched(out)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="RLIMIT_AS")
def test_edges_on_huge_png_under_3gb(tmp_path, big_pngs):
    for name in ("big13k.png", "big60k.png"):
        proc, peak = _limited(["edges", big_pngs / name, "-o", tmp_path / "e.png"], tmp_path)
        assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
        assert "image needs ~" in proc.stderr and "address-space limit" in proc.stderr, proc.stderr
        assert peak < 500 * 2**20, peak


def test_edges_on_a_small_png_still_work(tmp_path):
    from PIL import Image
    img = np.zeros((40, 40), np.uint8)
    img[10:30, 10:30] = 255
    Image.fromarray(img).save(tmp_path / "sq.png")
    npr("edges", tmp_path / "sq.png", "-o", tmp_path / "e.json", check=True)
    assert json.loads((tmp_path / "e.json").read_text())["strokes"]


# ------------------------------------------------------------------------------- bench CSV

HEADER = "knob,setting,error,error_unit,seconds,scene,length_ratio,rays\n"


@pytest.mark.parametrize("content, phrase", [
    (bytes(range(256)) * 20, "not UTF-8"),
    (b"", "no column"),
    (b"knob,setting\nx,y\n", "no column error"),
    (HEADER.encode(), "no rows"),
    ((HEADER + "simplify,1px,abc,px,0.1,sphere,1,0\n").encode(), ":2: error: not a number: 'abc'"),
    ((HEADER + "simplify,1px,nan,px,0.1,sphere,1,0\n").encode(), "must be a number from 0 to 1e100"),
    ((HEADER + "simplify,1px,1e308,px,0.1,sphere,1,0\n").encode(), "got '1e308'"),
    ((HEADER + "simplify,1px,1,px,-2,sphere,1,0\n").encode(), "seconds: must be"),
    ((HEADER + "simplify,1px,1,px,2,sphere,1\n").encode(), "expected 8 fields"),
    ((HEADER + "simplify,1px,1,px,2,sphere,1,x\n").encode(), "rays: not a count"),
    ((HEADER + "simplify,1px,1,px,2,sphere,1,1\x00\n").encode(), "not a count"),
])
def test_bench_from_bad_csv_writes_nothing(tmp_path, content, phrase):
    src = tmp_path / "in.csv"
    src.write_bytes(content)
    out = tmp_path / "out"
    out.mkdir()
    res = npr("bench", "accuracy", "--from-csv", src, "--out-dir", out)
    _error(res, "in.csv", phrase)
    assert list(out.iterdir()) == []
    (out / "accuracy.csv").write_bytes(PRECIOUS)
    (out / "accuracy.png").write_bytes(PRECIOUS)
    npr("bench", "accuracy", "--from-csv", src, "--out-dir", out)
    _untouched(out / "accuracy.csv", out / "accuracy.png")


def test_bench_from_good_csv(tmp_path):
    src = tmp_path / "in.csv"
    src.write_text(HEADER + "simplify,1px (10 points),0.5,px_hausdorff,0.01,sphere,nan,0\n")
    npr("bench", "accuracy", "--from-csv", src, "--out-dir", tmp_path, check=True)
    assert (tmp_path / "accuracy.csv").read_text().startswith(HEADER)


# ------------------------------------------------------------------------------ camera paths

GOOD = {"eye": [3, 2, 4], "target": [0.5, 0.5, 0.5]}


@pytest.mark.parametrize("entry, phrase", [
    ({**GOOD, "fov": 0}, "fov must be a number of degrees in [0.01, 179], got 0"),
    ({**GOOD, "fov": -30}, "got -30"),
    ({**GOOD, "fov": 500}, "got 500"),
    ({**GOOD, "fov": "wide"}, 'got "wide"'),
    ({**GOOD, "fovy": 30}, "unknown key 'fovy'"),
    ({"eye": [1, 1, 1], "target": [1, 1, 1]}, "eye and target are the same point"),
    ({"eye": [0, 5, 0], "target": [0, 0, 0]}, "up is parallel to the view direction"),
    ({**GOOD, "up": [0, 0, 0]}, "up is the zero vector"),
    ({"eye": [1, 2], "target": [0, 0, 0]}, "eye must be [x, y, z]"),
    ({"target": [0, 0, 0]}, "no 'eye'"),
    (7, "expected an object"),
])
def test_camera_path_validated(tmp_path, cube, entry, phrase):
    path = tmp_path / "path.json"
    path.write_text(json.dumps([GOOD, entry]))
    out = tmp_path / "f-{frame}.svg"
    res = npr("render", cube, "-o", out, "--camera-path", path)
    _error(res, "path.json: camera 1: ", phrase)
    assert not list(tmp_path.glob("f-*.svg"))


@pytest.mark.parametrize("text, phrase", [
    ("{}", "expected a JSON list"), ("[]", "no cameras"), ("[" * 100_000, "not JSON"),
    ('[{"eye": [NaN, 0, 0], "target": [0, 0, 0]}]', "finite numbers"),
])
def test_camera_path_file_shape(tmp_path, cube, text, phrase):
    path = tmp_path / "path.json"
    path.write_text(text)
    _error(npr("render", cube, "-o", tmp_path / "x.svg", "--camera-path", path), "path.json", phrase)


def test_camera_path_good(tmp_path, cube):
    path = tmp_path / "path.json"
    path.write_text(json.dumps([GOOD, {**GOOD, "fov": 60, "up": [0, 0, 2]}]))
    npr("render", cube, "-o", tmp_path / "f.svg", "--camera-path", path, check=True)
    assert (tmp_path / "f-0001.svg").exists()


# -------------------------------------------------------------------------------------- scale

def _points(doc: dict) -> dict:
    return {(s["type"], s["qi"], k): np.asarray(s["points"]) for k, s in enumerate(doc["strokes"])}


@pytest.mark.parametrize("ortho", [False, True])
def test_tiny_and_huge_meshes_draw_like_a_unit_one(tmp_path, ortho):
    parts = trimesh_parts(icosphere(3), names=["ball"])
    cube_v = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float) * 0.8 + 0.6
    import trimesh
    box = trimesh.convex.convex_hull(cube_v)
    parts += trimesh_parts(box, names=["box"])
    docs = {}
    for scale in (1.0, 1e-12, 1e12):
        model = write_obj(tmp_path / f"m{scale:g}.obj", [(n, v * scale, f) for n, v, f in parts])
        out = tmp_path / f"m{scale:g}.json"
        args = ["render", model, "-o", out, "--size", "300x300", "--hidden"] + (["--ortho"] if ortho else [])
        npr(*args, check=True)
        docs[scale] = _points(json.loads(out.read_text()))
    ref = docs[1.0]
    assert len(ref) > 4
    span = np.ptp(np.concatenate(list(ref.values())), axis=0)
    assert span.min() > 150, span   # framed, not a dot
    for scale in (1e-12, 1e12):
        assert docs[scale].keys() == ref.keys(), scale
        for key, xy in ref.items():
            other = docs[scale][key]
            assert other.shape == xy.shape and np.abs(other - xy).max() < 0.5, (scale, key)


# ------------------------------------------------------------------------------------ readers

def test_obj_zero_based_indices(tmp_path):
    model = tmp_path / "zero.obj"
    model.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 0 1 2\nf 1 2 3\n")
    _error(npr("info", model), "zero.obj", "line 5", "OBJ indices start at 1")


def test_obj_line_continuation(tmp_path):
    joined = tmp_path / "joined.obj"
    joined.write_text(CUBE)
    cont = tmp_path / "cont.obj"
    cont.write_text(CUBE.replace("v 1 1 1", "v 1 \\\n 1 1").replace("f 1 4 3 2", "f 1 4 \\\r\n3 2")
                    .replace("f 4 1 5 8\n", "f 4 1 5 \\  \n8 \\"))
    a = json.loads(npr("info", joined, "--json", check=True).stdout)
    b = json.loads(npr("info", cont, "--json", check=True).stdout)
    for key in ("faces", "vertices", "boundary_edges", "bounding_box", "faces_reoriented"):
        assert a[key] == b[key], key
    out = [tmp_path / "a.json", tmp_path / "b.json"]
    for model, o in zip((joined, cont), out):
        npr("render", model, "-o", o, "--size", "120x120", check=True)
    assert json.loads(out[0].read_text())["strokes"] == json.loads(out[1].read_text())["strokes"]


def _binary_stl(tris: np.ndarray) -> bytes:
    rec = np.zeros(len(tris), [("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
    rec["v"] = tris
    return b"\0" * 80 + struct.pack("<I", len(tris)) + rec.tobytes()


def test_truncated_stl(tmp_path):
    import trimesh
    ball = icosphere(2)
    data = _binary_stl(np.asarray(ball.vertices)[ball.faces])
    whole = tmp_path / "whole.stl"
    whole.write_bytes(data)
    npr("info", whole, check=True)
    for cut in (len(data) - 1, len(data) // 2, 84, 40):
        part = tmp_path / f"cut{cut}.stl"
        part.write_bytes(data[:cut])
        _error(npr("info", part), part.name, "truncated STL")
    text = trimesh.exchange.stl.export_stl_ascii(ball).encode()
    (tmp_path / "text.stl").write_bytes(text)
    npr("info", tmp_path / "text.stl", check=True)
    (tmp_path / "text_cut.stl").write_bytes(text[: len(text) // 2])
    _error(npr("info", tmp_path / "text_cut.stl"), "text_cut.stl", "truncated STL")


def _grid_strips(n: int):
    """An n x n vertex grid (z a bump) as strips, one per row: (vertices (n*n, 3), strips)."""
    y, x = np.mgrid[0:n, 0:n].astype(float) / (n - 1)
    vertices = np.stack([x.ravel(), y.ravel(), 0.2 * np.sin(3 * x.ravel()) * np.cos(2 * y.ravel())], axis=1)
    idx = np.arange(n * n).reshape(n, n)
    strips = [np.stack([idx[r + 1], idx[r]], axis=1).ravel() for r in range(n - 1)]
    return vertices, strips


def _ply(vertices, lists, binary: bool) -> bytes:
    fmt = "binary_little_endian" if binary else "ascii"
    head = (f"ply\nformat {fmt} 1.0\ncomment strips\nelement vertex {len(vertices)}\nproperty float x\n"
            f"property float y\nproperty float z\nelement tristrips {len(lists)}\n"
            "property list int int vertex_indices\nend_header\n").encode()
    if binary:
        body = np.asarray(vertices, "<f4").tobytes() + b"".join(
            struct.pack("<i", len(s)) + np.asarray(s, "<i4").tobytes() for s in lists)
    else:
        body = "".join(f"{x:.6f} {y:.6f} {z:.6f}\n" for x, y, z in vertices).encode() + b"".join(
            (" ".join(map(str, [len(s), *s])) + "\n").encode() for s in lists)
    return head + body


@pytest.mark.parametrize("binary", [False, True])
def test_ply_triangle_strips(tmp_path, binary):
    n = 12
    vertices, strips = _grid_strips(n)
    one = np.concatenate([np.append(s, -1) for s in strips])[:-1]    # one list, strips split by -1
    ply = tmp_path / "strips.ply"
    ply.write_bytes(_ply(vertices, [one], binary))
    many = tmp_path / "many.ply"
    many.write_bytes(_ply(vertices, strips, binary))
    tris = []
    for r in range(n - 1):
        for c in range(n - 1):
            a, b, d, e = r * n + c, r * n + c + 1, (r + 1) * n + c, (r + 1) * n + c + 1
            tris += [(d, a, e), (e, a, b)]
    held = vertices.astype(np.float32).astype(float) if binary else np.round(vertices, 6)   # what the PLY holds
    obj = write_obj(tmp_path / "grid.obj", [("grid", held, np.array(tris))])
    ref = json.loads(npr("info", obj, "--json", check=True).stdout)
    for model in (ply, many):
        got = json.loads(npr("info", model, "--json", check=True).stdout)
        assert got["faces"] == 2 * (n - 1) ** 2
        assert got["faces_reoriented"] == 0     # alternate strip triangles wind alike
        for key in ("faces", "vertices", "boundary_edges", "nonmanifold_edges", "components"):
            assert got[key] == ref[key], key
        out = tmp_path / f"{model.stem}.json"
        npr("render", model, "-o", out, "--size", "150x150", check=True)
    ref_out = tmp_path / "grid.json"
    npr("render", obj, "-o", ref_out, "--size", "150x150", check=True)
    assert json.loads(ref_out.read_text())["strokes"] == json.loads(out.read_text())["strokes"]


def test_truncated_ply_strips(tmp_path):
    vertices, strips = _grid_strips(6)
    data = _ply(vertices, strips, True)
    model = tmp_path / "cut.ply"
    model.write_bytes(data[:-7])
    _error(npr("info", model), "cut.ply", "truncated PLY")
