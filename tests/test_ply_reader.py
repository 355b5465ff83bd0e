"""Our PLY reader (nprcli/mesh/ply_reader) gives bit for bit the arrays and object names that
trimesh gives for the same file, on the shared bunny and truck and on files written here with
every layout the format allows (ascii, both byte orders, extra properties in any order, any
count and index types, other elements, quads and larger polygons); bad files are one-line
errors naming the file; rendering a PLY or an OBJ does not import trimesh."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
import trimesh

from nprcli.mesh.load import _read_trimesh, load_objects
from nprcli.mesh.ply_reader import polygon_triangles
from tests.support import MODELS, REPO, assert_one_line_error, npr

NP = {"char": "i1", "uchar": "u1", "short": "i2", "ushort": "u2", "int": "i4", "uint": "u4",
      "float": "f4", "double": "f8", "int8": "i1", "uint8": "u1", "int16": "i2", "uint16": "u2",
      "int32": "i4", "uint32": "u4", "float32": "f4", "float64": "f8", "int64": "i8", "uint64": "u8"}


# ------------------------------------------------------------------------------ writing PLY

def _column(kind: str, rows: int, rng) -> np.ndarray:
    """Arbitrary values of PLY type ``kind`` for a property we do not read."""
    t = np.dtype(NP[kind])
    if t.kind == "f":
        return rng.normal(size=rows).astype(t)
    return rng.integers(0, min(np.iinfo(t).max, 200), rows).astype(t)


def write_ply(path, vertices, polys, fmt="binary_little_endian", *, xyz="float",
              vertex_extra=(("nx", "float"), ("red", "uchar")), before_xyz=(("quality", "double"),),
              count="uchar", index="int", face_before=(("flags", "uchar"),), face_after=(("red", "uchar"),),
              elements_before=(), elements_after=(), seed=0):
    """Write a PLY of ``vertices`` (V, 3) and ``polys`` (lists of vertex indices) with the given
    extra vertex and face properties (name, type) and extra elements (name, rows, [(property,
    type) or (property, "list", count type, item type)]) placed before the vertices and after
    the faces."""
    rng = np.random.default_rng(seed)
    v = np.asarray(vertices)
    vprops = [(n, t) for n, t in before_xyz] + [("x", xyz)] + list(vertex_extra[:1]) + \
             [("y", xyz), ("z", xyz)] + list(vertex_extra[1:])
    vcols = {n: (v[:, "xyz".index(n)].astype(NP[t]) if n in "xyz" else _column(t, len(v), rng)) for n, t in vprops}
    fcols_before = {n: _column(t, len(polys), rng) for n, t in face_before}
    fcols_after = {n: _column(t, len(polys), rng) for n, t in face_after}
    head = [f"ply\nformat {fmt} 1.0\ncomment written by tests/test_ply_reader.py\n"]

    def element_head(name, rows, props):
        head.append(f"element {name} {rows}\n")
        for p in props:
            head.append(f"property {p[1]} {p[0]}\n" if len(p) == 2 else f"property list {p[2]} {p[3]} {p[0]}\n")

    extras = [(name, rows, props, _extra_rows(rows, props, rng)) for name, rows, props in elements_before]
    for name, rows, props, _ in extras:
        element_head(name, rows, props)
    element_head("vertex", len(v), vprops)
    element_head("face", len(polys), list(face_before) + [("vertex_indices", "list", count, index)] + list(face_after))
    tail = [(name, rows, props, _extra_rows(rows, props, rng)) for name, rows, props in elements_after]
    for name, rows, props, _ in tail:
        element_head(name, rows, props)
    head.append("end_header\n")
    vrows = [[(vcols[n][i], t) for n, t in vprops] for i in range(len(v))]
    frows = [[(fcols_before[n][i], t) for n, t in face_before] + [(np.asarray(p), (count, index))]
             + [(fcols_after[n][i], t) for n, t in face_after] for i, p in enumerate(polys)]
    body = [_rows(r, fmt) for _, _, _, r in extras] + [_rows(vrows, fmt), _rows(frows, fmt)] + \
           [_rows(r, fmt) for _, _, _, r in tail]
    path.write_bytes("".join(head).encode() + b"".join(body))
    return path


def _extra_rows(rows, props, rng):
    out = []
    for _ in range(rows):
        row = []
        for p in props:
            if len(p) == 2:
                row.append((_column(p[1], 1, rng)[0], p[1]))
            else:
                n = int(rng.integers(0, 5)) if p[-1] == "ragged" else 3
                row.append((_column(p[3], n, rng), (p[2], p[3])))
        out.append(row)
    return out


def _rows(rows, fmt) -> bytes:
    """Rows of (value, type) or (list, (count type, item type)) as the format stores them."""
    if fmt == "ascii":
        def text(x):
            return repr(float(x)) if np.asarray(x).dtype.kind == "f" else str(int(x))
        lines = []
        for row in rows:
            parts = []
            for value, t in row:
                parts += [str(len(value))] + [text(x) for x in value] if isinstance(t, tuple) else [text(value)]
            lines.append(" ".join(parts) + "\n")
        return "".join(lines).encode()
    e = "<" if fmt == "binary_little_endian" else ">"
    out = []
    for row in rows:
        for value, t in row:
            if isinstance(t, tuple):
                out.append(np.array([len(value)], e + NP[t[0]]).tobytes() + np.asarray(value, e + NP[t[1]]).tobytes())
            else:
                out.append(np.array([value], e + NP[t]).tobytes())
    return b"".join(out)


def assert_same_as_trimesh(path):
    ours, theirs = load_objects(path), _read_trimesh(path)
    assert [o.name for o in ours] == [o.name for o in theirs]
    for a, b in zip(ours, theirs):
        assert a.vertices.dtype == b.vertices.dtype == np.float64
        assert a.faces.dtype == b.faces.dtype == np.int64
        assert a.vertices.shape == b.vertices.shape and a.vertices.tobytes() == b.vertices.tobytes()
        assert a.faces.shape == b.faces.shape and np.array_equal(a.faces, b.faces)
        assert a.labels == b.labels is None
    return ours


# ------------------------------------------------------------------------------ test meshes

@pytest.fixture(scope="module")
def bunny():
    m = trimesh.load(MODELS / "stanford-bunny.obj", process=False, force="mesh")
    return np.asarray(m.vertices), np.asarray(m.faces)


@pytest.fixture(scope="module")
def truck():
    m = trimesh.load(MODELS / "truck.obj", process=False, force="mesh")
    return np.asarray(m.vertices), np.asarray(m.faces)


def polygon_grid(n=7):
    """A bumpy grid of quads with a triangle, a pentagon and a hexagon among them: (V, 3), polys."""
    i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
    v = np.stack([i.ravel(), j.ravel(), 0.1 * np.sin(i.ravel() + 2 * j.ravel())], axis=1).astype(float)
    at = (n + 1) * i[:-1, :-1].ravel() + j[:-1, :-1].ravel()
    polys = [[a, a + n + 1, a + n + 2, a + 1] for a in at.tolist()]
    polys[3] = polys[3][:3]                                        # a triangle
    polys[10] = polys[10][:2] + [len(v), len(v) + 1] + polys[10][2:]   # a hexagon through two new vertices
    polys[12] = polys[12][:3] + [len(v) + 2] + polys[12][3:]         # a pentagon
    v = np.concatenate([v, [[1.3, 3.2, 0.5], [1.5, 3.6, 0.4], [1.4, 4.5, 0.2]]])
    return v, polys


# -------------------------------------------------------------------------------- the same

@pytest.mark.parametrize("encoding", ["binary", "ascii"])
@pytest.mark.parametrize("model", ["bunny", "truck"])
def test_trimesh_written_models(request, tmp_path, model, encoding):
    v, f = request.getfixturevalue(model)
    path = tmp_path / f"{model}.ply"
    path.write_bytes(trimesh.Trimesh(v, f, process=False).export(file_type="ply", encoding=encoding))
    ours = assert_same_as_trimesh(path)
    assert len(ours[0].faces) == len(f)


LAYOUTS = {
    "little": {},
    "big": {"fmt": "binary_big_endian"},
    "ascii": {"fmt": "ascii"},
    "double_uint_counts": {"xyz": "double", "count": "uint", "index": "uint"},
    "int_counts_big": {"fmt": "binary_big_endian", "count": "int", "index": "int32", "xyz": "float32"},
    "short_counts_ascii": {"fmt": "ascii", "count": "ushort", "index": "uint32", "xyz": "double"},
    "bare": {"vertex_extra": (), "before_xyz": (), "face_before": (), "face_after": ()},
    "other_elements": {"elements_before": [("camera", 2, [("view_px", "float"), ("k", "int64")])],
                       "elements_after": [("edge", 3, [("vertex1", "int"), ("vertex2", "int")]),
                                          ("material", 2, [("tag", "list", "uchar", "char"), ("s", "short")])]},
    "other_elements_ascii": {"fmt": "ascii",
                             "elements_after": [("edge", 2, [("vertex1", "int"), ("vertex2", "int")])]},
}


@pytest.mark.parametrize("layout", sorted(LAYOUTS))
def test_layouts_of_the_bunny(bunny, tmp_path, layout):
    v, f = bunny
    path = write_ply(tmp_path / f"bunny {layout}.v1.ply", v, f.tolist(), **LAYOUTS[layout])
    ours = assert_same_as_trimesh(path)
    assert np.array_equal(ours[0].faces, f)
    assert np.array_equal(ours[0].vertices, v.astype(np.dtype(NP[LAYOUTS[layout].get("xyz", "float")])))


@pytest.mark.parametrize("fmt", ["ascii", "binary_little_endian"])
def test_quads_as_trimesh_splits_them(tmp_path, fmt):
    v, polys = polygon_grid()
    quads = [p for p in polys if len(p) == 4]
    path = write_ply(tmp_path / "quads.ply", v, quads, fmt)
    ours = assert_same_as_trimesh(path)
    assert len(ours[0].faces) == 2 * len(quads)


def test_mixed_polygons_ascii_as_trimesh(tmp_path):
    v, polys = polygon_grid()
    polys = polys + [[0, 1], [2]]                   # a two- and a one-vertex face: dropped
    ours = assert_same_as_trimesh(write_ply(tmp_path / "mixed.ply", v, polys, "ascii", count="int"))
    assert len(ours[0].faces) == sum(max(len(p) - 2, 0) for p in polys)


@pytest.mark.parametrize("count", ["uchar", "int"])
@pytest.mark.parametrize("fmt", ["binary_little_endian", "binary_big_endian"])
def test_mixed_polygons_binary(tmp_path, fmt, count):
    """trimesh cannot read a binary PLY whose faces differ in size; ours gives what it (and we)
    give for the same file in ascii."""
    v, polys = polygon_grid()
    ascii_ = load_objects(write_ply(tmp_path / "mixed_ascii.ply", v, polys, "ascii"))[0]
    binary = load_objects(write_ply(tmp_path / "mixed.ply", v, polys, fmt, count=count))[0]
    assert binary.vertices.tobytes() == ascii_.vertices.tobytes()
    assert np.array_equal(binary.faces, ascii_.faces)


@pytest.mark.parametrize("fmt", ["ascii", "binary_little_endian", "binary_big_endian"])
def test_other_elements_with_lists_of_any_lengths_are_skipped(bunny, tmp_path, fmt):
    v, f = bunny
    ragged = [("tag", "list", "uchar", "char", "ragged"), ("s", "short"), ("w", "list", "int", "double", "ragged")]
    plain = load_objects(write_ply(tmp_path / "plain.ply", v, f.tolist(), fmt))[0]
    path = write_ply(tmp_path / "ragged.ply", v, f.tolist(), fmt, elements_before=[("material", 5, ragged)],
                     elements_after=[("note", 7, ragged[:1])])
    got = load_objects(path)[0]
    assert got.vertices.tobytes() == plain.vertices.tobytes() and np.array_equal(got.faces, plain.faces)


def test_polygon_triangles_order():
    counts = np.array([4, 3, 5, 2, 4])
    flat = np.arange(counts.sum())
    got = polygon_triangles(counts, flat)
    assert got.tolist() == [[4, 5, 6],                          # the triangle
                            [0, 1, 2], [14, 15, 16],            # each quad's (0, 1, 2)
                            [2, 3, 0], [16, 17, 14],            # each quad's (2, 3, 0)
                            [7, 8, 9], [7, 9, 10], [7, 10, 11]]  # the pentagon's fan


def test_vertex_with_a_list_property_and_negative_zero(tmp_path):
    v = np.array([[-0.0, 0, 0], [1, -0.0, 0], [0, 1, -0.0], [0.25, 0.25, 1]])
    f = [[0, 1, 2], [0, 1, 3], [1, 2, 3], [2, 0, 3]]
    for fmt in ("ascii", "binary_big_endian"):
        path = write_ply(tmp_path / f"z_{fmt}.ply", v, f, fmt, xyz="double",
                         elements_before=[("meta", 1, [("key", "list", "int", "uchar")])])
        ours = assert_same_as_trimesh(path)
        assert not np.signbit(ours[0].vertices).any()


def test_texture_coordinates_left_to_trimesh(tmp_path, bunny):
    """trimesh splits a mesh with UVs along its seams and names a material: such files are still
    read by trimesh, and so come out as before."""
    v, f = bunny
    path = write_ply(tmp_path / "uv.ply", v, f.tolist(), vertex_extra=(("s", "float"), ("t", "float")))
    ours, theirs = load_objects(path), _read_trimesh(path)
    assert ours[0].labels is not None and ours[0].labels["material"][1] == theirs[0].labels["material"][1]
    assert ours[0].vertices.tobytes() == theirs[0].vertices.tobytes()


# ----------------------------------------------------------------------------------- errors

def _tetra_ply(tmp_path, name, fmt="binary_little_endian", **kw):
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])
    return write_ply(tmp_path / name, v, [[0, 1, 2], [0, 1, 3], [1, 2, 3], [2, 0, 3]], fmt, **kw)


def _error(tmp_path, name, data, words):
    path = tmp_path / name
    path.write_bytes(data)
    res = npr("info", path)
    assert_one_line_error(res, name)
    assert res.exit_code == 2
    assert words in res.stderr, res.stderr


def test_truncated_binary(tmp_path):
    data = _tetra_ply(tmp_path, "whole.ply").read_bytes()
    body = data.index(b"end_header\n") + len(b"end_header\n")
    for cut in (body, body + 7, body + 60, len(data) - 1):
        _error(tmp_path, f"cut{cut}.ply", data[:cut], "truncated PLY")


def test_truncated_and_overlong_ascii(tmp_path):
    data = _tetra_ply(tmp_path, "whole.ply", "ascii").read_bytes()
    lines = data.splitlines(keepends=True)
    _error(tmp_path, "short.ply", b"".join(lines[:-1]), "truncated PLY")
    _error(tmp_path, "long.ply", data + lines[-1], "after the last element")
    _error(tmp_path, "halfrow.ply", b"".join(lines[:-1]) + b"3 1 2\n", "row 3 of element 'face'")
    _error(tmp_path, "nan_count.ply", b"".join(lines[:-1]) + b"nan 1 2 3 0 0\n", "row 3 of element 'face'")
    _error(tmp_path, "word.ply", data.replace(b"\n0 ", b"\nzero ", 1), "'zero' is not a number")


def test_wrong_counts_and_trailing_bytes_binary(tmp_path):
    data = _tetra_ply(tmp_path, "whole.ply").read_bytes()
    _error(tmp_path, "more.ply", data + b"\0" * 5, "5 bytes after the last element")
    _error(tmp_path, "fewer.ply", data.replace(b"element face 4", b"element face 3"), "after the last element")
    _error(tmp_path, "many.ply", data.replace(b"element face 4", b"element face 9999999999"), "truncated PLY")


@pytest.mark.parametrize("header, words", [
    (b"ply\nformat binary_middle_endian 1.0\nend_header\n", "unknown format"),
    (b"ply\nformat ascii 1.0\nelement vertex 3\nproperty flot x\nend_header\n", "bad header line"),
    (b"ply\nformat ascii 1.0\nelement vertex -3\nend_header\n", "bad header line"),
    (b"ply\nformat ascii 1.0\nproperty float x\nend_header\n", "bad header line"),
    (b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float x\nend_header\n", "twice"),
    (b"ply\nformat ascii 1.0\nelement vertex 0\n", "no end_header"),
    (b"ply\nelement vertex 0\nend_header\n", "no format line"),
    (b"PLX\nformat ascii 1.0\nend_header\n", "no 'ply'"),
    (b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nelement face 1\n"
     b"property list uchar int vertex_indices\nend_header\n0 0\n3 0 0 0\n", "no z coordinate"),
    (b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\n"
     b"element face 1\nproperty list uchar int a\nproperty list uchar int b\nend_header\n0 0 0\n1 0 1 0\n",
     "no vertex_indices list"),
    (b"", "empty file"),
])
def test_bad_headers(tmp_path, header, words):
    _error(tmp_path, "bad.ply", header, words)


BARE = {"vertex_extra": (), "before_xyz": (), "face_before": (), "face_after": ()}


def test_bad_values_name_the_file(tmp_path):
    ok = _tetra_ply(tmp_path, "ok.ply", "ascii", **BARE).read_bytes()
    assert b"\n1.0 0.0 0.0\n" in ok and b"\n3 2 0 3\n" in ok
    _error(tmp_path, "nan.ply", ok.replace(b"\n1.0 0.0 0.0\n", b"\nnan 0.0 0.0\n"), "NaN or infinite")
    _error(tmp_path, "inf.ply", ok.replace(b"\n1.0 0.0 0.0\n", b"\n1.0 -inf 0.0\n"), "NaN or infinite")
    _error(tmp_path, "index.ply", ok.replace(b"\n3 2 0 3\n", b"\n3 2 0 4\n"), "face indices outside")
    _error(tmp_path, "negative.ply", ok.replace(b"\n3 2 0 3\n", b"\n3 2 0 -1\n"), "face indices outside")
    big = _tetra_ply(tmp_path, "big.ply", "binary_big_endian", index="uint", **BARE).read_bytes()
    _error(tmp_path, "index_big.ply", big[:-4] + b"\xff" * 4, "face indices outside")
    nan = _tetra_ply(tmp_path, "nan_big.ply", "binary_big_endian", xyz="double", **BARE).read_bytes()
    at = nan.index(b"end_header\n") + 11 + 8
    _error(tmp_path, "nan_big.ply", nan[:at] + np.array([np.nan], ">f8").tobytes() + nan[at + 8:], "NaN or infinite")
    _error(tmp_path, "points.ply", ok.replace(b"element face 4", b"element face 0").split(b"\n3 ")[0] + b"\n",
           "no faces")


# ----------------------------------------------------------------------------------- imports

def test_rendering_ply_or_obj_does_not_import_trimesh(tmp_path, bunny):
    v, f = bunny
    ply = write_ply(tmp_path / "b.ply", v, f.tolist())
    obj = MODELS / "suzanne.obj"
    code = ("import sys, json\nfrom nprcli.cli import main\n"
            "try:\n    main(sys.argv[1:], standalone_mode=False)\nfinally:\n"
            "    print(json.dumps(sorted(m for m in sys.modules if m.split('.')[0] in ('trimesh', 'scipy'))))\n")
    for model in (ply, obj):
        out = tmp_path / "o.svg"
        proc = subprocess.run([sys.executable, "-c", code, "render", str(model), "-o", str(out), "--size", "120x120"],
                              capture_output=True, text=True, cwd=REPO, timeout=300,
                              stdin=subprocess.DEVNULL)
        assert proc.returncode == 0, proc.stderr
        assert json.loads(proc.stdout.strip().splitlines()[-1]) == [], model.name
        assert out.stat().st_size > 0
