"""The compiled OBJ parser (nprcli/kernels/obj) against the numpy reader: the same vertices,
indices, polygon sizes, object breaks and labels, or the same error (it gives way to the numpy
reader on anything unusual)."""

import numpy as np
import pytest

from nprcli.mesh.obj_reader import read_obj
from tests.support import MODELS


@pytest.fixture(autouse=True, params=["one part", "two parts"])
def halves(request, monkeypatch):
    """Every test with the file parsed whole and in two halves on two threads."""
    from nprcli.mesh import obj_reader
    monkeypatch.setattr(obj_reader, "PARALLEL_BYTES", 4_000_000 if request.param == "one part" else 0)


def both(monkeypatch, path):
    out = []
    for mode in ("0", "1"):
        monkeypatch.setenv("NPR_JIT", mode)
        labels = {}
        try:
            out.append((read_obj(path, labels), labels))
        except Exception as e:  # noqa: BLE001  the same error both ways
            out.append((type(e), str(e)))
    return out


def assert_same_read(a, b):
    if isinstance(a[0], type):
        assert a == b
        return
    (va, ia, ca, ba), la = a
    (vb, ib, cb, bb), lb = b
    assert va.dtype == vb.dtype and va.shape == vb.shape and np.array_equal(va.view(np.uint64), vb.view(np.uint64))
    assert ia.dtype == ib.dtype and np.array_equal(ia, ib)
    assert np.array_equal(ca, cb)
    assert ba == bb and la == lb


@pytest.mark.parametrize("model", sorted(p.name for p in MODELS.glob("*.obj")))
def test_shared_models(monkeypatch, model):
    assert_same_read(*both(monkeypatch, MODELS / model))


CASES = {
    "plain": "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    "no final newline": "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3",
    "tabs and crlf": "v\t0.5\t0 0\r\nv 1 0\t0\r\nv 0 1 0\r\nf\t1 2\t3\r\n",
    "slashes, uv, normals": "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\nf 1/1/1 2/1/1 3//1\nf 3/1 2/1 1/1\n",
    "negative indices": "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf -4 -3 -2\nf -3 -1 -2\n",
    "objects and labels": "# c\no first\nmtllib a.mtl\nusemtl red\nv 0 0 0\nv 1 0 0\nv 0 1 0\ng top side\nf 1 2 3\n"
                          "o second one \nusemtl\tblue\nv 0 0 1\nf 1 2 4\ng  \ngx\nf 2 3 4\nofoo\n",
    "quads and polygons": "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv .5 1.5 0\nf 1 2 3 4\nf 4 3 5\nf 1 2 3 5 4\n",
    "numbers": "v 1e-3 -2.5E+2 +.5\nv 1. -0.000000 123456789012345678901234\nv 0.1234567890123456789 1e300 7e-310\n"
               "v 3.14159265358979311599796346854 -1e22 1e23\nf 1 2 3\nf 2 3 4\n",
    "weights": "v 0 0 0 1\nv 1 0 0 1\nv 0 1 0 1\nv 1 1 1\nf 1 2 3\nf 2 3 4\n",
    "index 0": "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n",
    "two coordinates": "v 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    "bad number": "v 0 0 0\nv 1 x 0\nv 0 1 0\nf 1 2 3\n",
    "nan": "v 0 0 nan\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    "bad index": "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3.5\n",
    "utf-8 names": "o caf\u00e9\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    "empty": "",
    "no faces": "v 0 0 0\n",
    "continuation": "v 0 0 \\\n 0\nv 1 0 0\nv 0 1 0\nf 1 2 \\\n3\n",
    "comment after": "v 0 0 0 # here\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
}


@pytest.mark.parametrize("name", list(CASES))
def test_cases(monkeypatch, tmp_path, name):
    p = tmp_path / "m.obj"
    p.write_bytes(CASES[name].encode("utf-8"))
    assert_same_read(*both(monkeypatch, p))


def test_random_numbers(monkeypatch, tmp_path):
    """Many formats of many numbers: %.6f, %.9g, repr, exponents."""
    rng = np.random.default_rng(5)
    x = rng.normal(size=(3000, 3)) * 10.0 ** rng.integers(-8, 8, size=(3000, 1))
    lines = []
    for i, row in enumerate(x):
        fmt = ["%.6f", "%.9g", "%r", "%.3e", "%.17g"][i % 5]
        lines.append("v " + " ".join(fmt % float(c) for c in row))
    lines += ["f %d %d %d" % (i + 1, i + 2, i + 3) for i in range(0, 2990, 3)]
    p = tmp_path / "r.obj"
    p.write_text("\n".join(lines) + "\n")
    a, b = both(monkeypatch, p)
    assert_same_read(a, b)


@pytest.mark.parametrize("name", ["plain", "no final newline", "tabs and crlf", "slashes, uv, normals",
                                  "negative indices", "objects and labels", "quads and polygons", "numbers",
                                  "weights", "empty", "no faces", "continuation"])
def test_fast_path_taken(monkeypatch, name):
    """These files are the compiled parser's own (not handed to the numpy reader)."""
    from nprcli.kernels import obj as k
    from nprcli.mesh.obj_reader import _join_continuations, _read_compiled
    raw = _join_continuations(CASES[name].encode())
    assert _read_compiled(k, raw, {}) is not None


@pytest.mark.parametrize("name", ["index 0", "two coordinates", "bad number", "nan", "bad index", "utf-8 names",
                                  "comment after"])
def test_fast_path_declines(name):
    from nprcli.kernels import obj as k
    from nprcli.mesh.obj_reader import _read_compiled
    assert _read_compiled(k, CASES[name].encode(), {}) is None


def test_few_long_numbers_parsed_by_python(monkeypatch, tmp_path):
    """A few numbers past the fast path (17 digits, big exponents) among short ones."""
    from nprcli.kernels import obj as k
    from nprcli.mesh.obj_reader import _read_compiled
    rng = np.random.default_rng(9)
    x = rng.normal(size=(2000, 3))
    fmts = ["%.17g" if i % 150 == 0 else "%.6f" for i in range(len(x))]
    lines = ["v " + " ".join(f % float(c) for c in row) for f, row in zip(fmts, x)]
    lines[7] = "v 1e-300 2.5e30 123456789012345678"
    lines += ["f 1 2 3"]
    p = tmp_path / "l.obj"
    p.write_text("\n".join(lines) + "\n")
    assert _read_compiled(k, p.read_bytes(), {}) is not None
    assert_same_read(*both(monkeypatch, p))
