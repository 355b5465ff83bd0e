"""Bad input through the real CLI (in process): one-line errors naming the file, no traceback,
exit != 0, and outputs that already exist are left byte-identical."""

from __future__ import annotations

import pytest

from tests.support import assert_one_line_error, icosphere, npr, trimesh_parts, write_obj

PRECIOUS = b"<svg>previous render, must survive</svg>\n"

TRI = "v 0 0 0\nv 1 0 0\nv 0 1 0\n"

BAD_MESHES = {
    "missing": None,
    "unknown_ext": ("model.xyz", b"0 0 0\n1 0 0\n0 1 0\n"),
    "binary_garbage_obj": ("garbage.obj", bytes((i * 97 + 13) % 256 for i in range(4096))),
    "text_garbage_obj": ("junk.obj", b"hello world\nv a b c\nv 1 2\nf 1 2 3\n"),
    "short_vertex_obj": ("short.obj", b"v 0 0\nv 1 0\nv 0 1\nf 1 2 3\n"),
    "no_faces_obj": ("nofaces.obj", TRI.encode()),
    "empty_obj": ("empty.obj", b""),
    "nan_obj": ("nan.obj", b"v nan 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\n"),
    "inf_obj": ("inf.obj", b"v inf 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"),
    "index_out_of_range_obj": ("index.obj", (TRI + "f 1 2 9\n").encode()),
    "truncated_off": ("trunc.off", b"OFF\n4 2 0\n0 0 0\n1 0 0\n"),
    "no_header_off": ("nohead.off", b"4 2 0\n0 0 0\n1 0 0\n"),
    "ply_point_cloud": ("points.ply", (
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
        "property float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n").encode()),
    "garbage_glb": ("garbage.glb", bytes((i * 31 + 7) % 256 for i in range(600))),
    "garbage_stl": ("garbage.stl", bytes((i * 53 + 3) % 256 for i in range(600))),
}


def _assert_untouched(out):
    assert out.read_bytes() == PRECIOUS
    stray = [p.name for p in out.parent.iterdir() if p.name.startswith(f".{out.name}.")]
    assert not stray, f"temporary files left behind: {stray}"


@pytest.mark.parametrize("case", sorted(BAD_MESHES))
def test_bad_mesh(case, tmp_path):
    spec = BAD_MESHES[case]
    if spec is None:
        model = tmp_path / "does_not_exist.obj"
    else:
        model = tmp_path / spec[0]
        model.write_bytes(spec[1])
    outs = [tmp_path / "out.svg", tmp_path / "out.png", tmp_path / "out.json"]
    for o in outs:
        o.write_bytes(PRECIOUS)
    args = ["render", model]
    for o in outs:
        args += ["-o", o]
    res = npr(*args)
    assert_one_line_error(res, model.name)
    assert res.exit_code == 2
    assert res.stdout == ""
    for o in outs:
        _assert_untouched(o)


def test_directory_as_model(tmp_path):
    out = tmp_path / "out.svg"
    out.write_bytes(PRECIOUS)
    res = npr("render", tmp_path, "-o", out)
    assert_one_line_error(res, str(tmp_path))
    _assert_untouched(out)


BAD_STYLES = {
    "misspelled_key": ("name: x\nline_sets:\n  - name: a\n    colr: black\n", "colr"),
    "string_for_number": ("name: x\nline_sets:\n  - name: a\n    thickness: thick\n", "thickness"),
    "negative_thickness": ("name: x\nline_sets:\n  - name: a\n    thickness: -1\n", "thickness"),
    "yaml_syntax": ("name: [\n", ""),
    "unknown_line_type": ("name: x\nline_sets:\n  - name: a\n    select:\n      types: [contuor]\n", "types"),
    "bad_color": ("name: x\nline_sets:\n  - name: a\n    color: blurple\n", "color"),
}


@pytest.fixture(scope="module")
def good_model(tmp_path_factory):
    return write_obj(tmp_path_factory.mktemp("good") / "ball.obj", trimesh_parts(icosphere(2)))


@pytest.mark.parametrize("case", sorted(BAD_STYLES))
def test_bad_style(case, tmp_path, good_model):
    text, key = BAD_STYLES[case]
    style = tmp_path / f"{case}.yaml"
    style.write_text(text)
    out = tmp_path / "out.svg"
    out.write_bytes(PRECIOUS)
    res = npr("render", good_model, "-o", out, "--style", style)
    assert_one_line_error(res, style.name)
    assert key in res.stderr
    _assert_untouched(out)
    # `npr style check` reports the same problem
    chk = npr("style", "check", style)
    assert_one_line_error(chk, style.name)


def test_unknown_bundled_style(tmp_path, good_model):
    out = tmp_path / "out.svg"
    out.write_bytes(PRECIOUS)
    res = npr("render", good_model, "-o", out, "--style", "no-such-style")
    assert_one_line_error(res, "no-such-style")
    _assert_untouched(out)


def test_output_folder_missing(tmp_path, good_model):
    target = tmp_path / "no" / "such" / "dir" / "out.svg"
    res = npr("render", good_model, "-o", target)
    assert_one_line_error(res, "out.svg")
    assert "does not exist" in res.stderr
    assert not target.parent.exists()


def test_output_parent_is_a_file(tmp_path, good_model):
    blocker = tmp_path / "afile"
    blocker.write_bytes(b"x")
    res = npr("render", good_model, "-o", blocker / "out.svg")
    assert_one_line_error(res, "out.svg")
    assert blocker.read_bytes() == b"x"


def test_output_folder_unwritable(tmp_path, good_model):
    """/proc refuses new files even for root, so this works whoever runs the tests."""
    res = npr("render", good_model, "-o", "/proc/npr_test_out.svg")
    assert_one_line_error(res, "npr_test_out.svg")
    assert "cannot write" in res.stderr


def test_one_bad_output_writes_nothing(tmp_path, good_model):
    """A bad second output name is refused before anything is written."""
    first = tmp_path / "first.svg"
    first.write_bytes(PRECIOUS)
    res = npr("render", good_model, "-o", first, "-o", tmp_path / "second.txt")
    assert_one_line_error(res, "second.txt")
    _assert_untouched(first)


@pytest.mark.parametrize("args,name", [
    (["--eye", "0,0,0", "--target", "0,0,0"], "ball.obj"),
    (["--eye", "1,1,1", "--target", "0,0,0", "--up", "1,1,1"], "ball.obj"),
])
def test_bad_camera(tmp_path, good_model, args, name):
    out = tmp_path / "out.svg"
    out.write_bytes(PRECIOUS)
    res = npr("render", good_model, "-o", out, *args)
    assert_one_line_error(res, name)
    _assert_untouched(out)
