"""Golden drawings (tests/golden/, written by `make golden`), `npr diff` and nprcli.testing.

Fresh renders must match the goldens within 0.05 px everywhere, and the SVGs must be
byte-identical on the platform and library versions that made them (tests/golden/manifest.json).
"""

from __future__ import annotations

import functools
import json
import re

import numpy as np
import pytest

from nprcli.testing import DIFF_DIR_ENV, UPDATE_ENV, GoldenWritten, assert_drawings_match
from tests.golden.make_goldens import HERE as GOLDEN, SIZE, cases, environment, render_case
from tests.support import MODELS, assert_one_line_error, npr

MANIFEST = json.loads((GOLDEN / "manifest.json").read_text())
SAME_PLATFORM = MANIFEST["environment"] == environment()
SPOT = MODELS / "spot.obj"
_POINTS = re.compile(r'points="([^"]+)"')


@functools.lru_cache(maxsize=None)
def fresh(file: str) -> bytes:
    return render_case(next(c for c in MANIFEST["cases"] if c["file"] == file))


def _unversioned(svg: bytes) -> bytes:
    """The SVG without the npr version in its metadata (a release changes no drawing)."""
    return re.sub(rb"generator=npr [^ <]+", b"generator=npr", svg, count=1)


# ------------------------------------------------------------------------------- the goldens

def test_goldens_cover_every_bundled_style():
    assert [c["file"] for c in MANIFEST["cases"]] == [c["file"] for c in cases()], "run `make golden`"
    assert all((GOLDEN / c["file"]).exists() for c in MANIFEST["cases"]), "run `make golden`"


@pytest.mark.parametrize("file", [c["file"] for c in MANIFEST["cases"]])
def test_render_matches_golden(file):
    assert_drawings_match(fresh(file), GOLDEN / file, tolerance=0.05)


@pytest.mark.skipif(not SAME_PLATFORM, reason="goldens made on another platform or library versions")
@pytest.mark.parametrize("file", [c["file"] for c in MANIFEST["cases"] if c["format"] == "svg"])
def test_svg_bytes_identical_to_golden(file):
    assert _unversioned(fresh(file)) == _unversioned((GOLDEN / file).read_bytes()), \
        f"{file}: same lines within 0.05 px but other bytes; if intended, run `make golden`"


@pytest.mark.parametrize("fmt", ["svg", "json"])
def test_goldens_are_what_npr_render_writes(tmp_path, fmt):
    out = tmp_path / f"spot-default.{fmt}"
    npr("render", SPOT, "--style", "default", "--size", "{}x{}".format(*SIZE), "-o", out, check=True)
    assert_drawings_match(out, GOLDEN / out.name, tolerance=0.05)
    if SAME_PLATFORM and fmt == "svg":
        assert _unversioned(out.read_bytes()) == _unversioned((GOLDEN / out.name).read_bytes())


# ---------------------------------------------------------------------------------- npr diff

@pytest.fixture(scope="module")
def renders(tmp_path_factory):
    """Two renders of spot with the same arguments and one from another view (SVG and JSON)."""
    d = tmp_path_factory.mktemp("diff")
    for name, view in (("a", "35,20"), ("b", "35,20"), ("c", "40,20")):
        for fmt in ("svg", "json"):
            npr("render", SPOT, "--style", "technical", "--size", "300x300", "--view", view,
                "-o", d / f"{name}.{fmt}", check=True)
    return d


def _shift_longest_polyline(svg: str, dx: float) -> str:
    """The SVG with its longest <polyline>/<polygon> moved dx px to the right."""
    found = list(_POINTS.finditer(svg))
    longest = max(found, key=lambda m: len(m.group(1).split()))
    xy = np.array(longest.group(1).replace(",", " ").split(), float).reshape(-1, 2) + [dx, 0]
    moved = " ".join(f"{x:.2f},{y:.2f}" for x, y in xy)
    return svg[:longest.start(1)] + moved + svg[longest.end(1):]


def test_diff_same_input_matches(renders):
    for fmt in ("svg", "json"):
        res = npr("diff", renders / f"a.{fmt}", renders / f"b.{fmt}")
        assert res.exit_code == 0, res.output
        assert "match at 0.5 px (largest deviation 0.000 px" in res.stdout


def test_diff_other_view_differs_unless_tolerance_is_huge(renders):
    res = npr("diff", renders / "a.json", renders / "c.json", "--json")
    assert res.exit_code == 1, res.output
    doc = json.loads(res.stdout)
    assert not doc["match"] and doc["max_deviation"] > 1 and doc["missing_length"] > 100
    assert {(g["layer"], g["type"]) for g in doc["groups"]} >= {("visible", "contour"), ("hidden", "contour")}
    assert npr("diff", renders / "a.svg", renders / "c.svg").exit_code == 1
    assert npr("diff", renders / "a.svg", renders / "c.svg", "--tolerance", "1000").exit_code == 0


def test_diff_bad_input_exits_2(renders, tmp_path):
    assert_one_line_error(res := npr("diff", renders / "a.svg", tmp_path / "gone.svg"), "gone.svg")
    assert res.exit_code == 2
    plain = tmp_path / "plain.svg"
    plain.write_text('<svg xmlns="http://www.w3.org/2000/svg"><polyline points="0,0 1,1"/></svg>')
    assert_one_line_error(res := npr("diff", plain, renders / "a.svg"), "plain.svg: not an npr drawing")
    assert res.exit_code == 2
    (tmp_path / "notes.json").write_text('{"strokes": 3}')
    assert npr("diff", renders / "a.json", tmp_path / "notes.json").exit_code == 2
    assert npr("diff", renders / "a.svg", renders / "b.svg", "--out", tmp_path / "x.jpg").exit_code == 2


def test_diff_catches_one_stroke_moved_one_pixel(tmp_path):
    golden = GOLDEN / "spot-default.svg"
    moved = tmp_path / "moved.svg"
    moved.write_text(_shift_longest_polyline(golden.read_text(), 1.0))
    res = npr("diff", golden, moved, "--json", "--out", tmp_path / "moved.png")
    assert res.exit_code == 1, res.output
    doc = json.loads(res.stdout)
    assert 0.5 < doc["max_deviation"] <= 1.0 + 1e-6
    assert 0 < doc["missing_length"] < 0.5 * doc["length_a"] and doc["extra_length"] > 0
    assert npr("diff", golden, moved, "--tolerance", "1.01").exit_code == 0
    # the overlay: the moved stroke red (A) and blue (B), the rest grey
    from PIL import Image
    rgb = np.asarray(Image.open(tmp_path / "moved.png").convert("RGB")).reshape(-1, 3)
    colors = {tuple(c) for c in np.unique(rgb, axis=0)}
    assert {(220, 40, 40), (30, 90, 230), (170, 170, 170)} <= colors


def test_diff_json_names_the_line_type_and_layer_that_moved(tmp_path):
    golden = GOLDEN / "spot-technical.json"
    doc = json.loads(golden.read_text())
    stroke = max((s for s in doc["strokes"] if s.get("line_set") == "visible" and s["type"] == "crease"),
                 key=lambda s: len(s["points"]))
    stroke["points"] = [[x + 1.0, y] for x, y in stroke["points"]]
    moved = tmp_path / "moved.json"
    moved.write_text(json.dumps(doc))
    res = npr("diff", golden, moved, "--json")
    assert res.exit_code == 1, res.output
    off = {(g["layer"], g["type"]) for g in json.loads(res.stdout)["groups"] if g["max_deviation"] > 0.5}
    assert off == {("visible", "crease")}


def test_diff_reads_outline_paths(tmp_path):
    """Variable-width strokes are filled outlines (<path>): moving one is caught too."""
    golden = GOLDEN / "spot-pencil.svg"
    svg = golden.read_text()
    m = re.search(r' d="(M [^"]+)"', svg)
    moved_d = re.sub(r"(-?[\d.]+),", lambda n: f"{float(n.group(1)) + 1:.2f},", m.group(1))
    (tmp_path / "moved.svg").write_text(svg[:m.start(1)] + moved_d + svg[m.end(1):])
    res = npr("diff", golden, tmp_path / "moved.svg")
    assert res.exit_code == 1 and "pencil" in res.stdout, res.output


def test_diff_reports_styling_apart(tmp_path):
    golden = GOLDEN / "spot-technical.svg"
    restyled = tmp_path / "restyled.svg"
    restyled.write_text(golden.read_text().replace('stroke="#000000"', 'stroke="#ff0000"')
                        .replace('inkscape:label="2 hidden"', 'inkscape:label="2 behind"'))
    res = npr("diff", golden, restyled, "--json")
    assert res.exit_code == 0, res.output
    style = {(s["layer"], s["what"]): (s["a"], s["b"]) for s in json.loads(res.stdout)["style"]}
    assert style == {("visible", "colors"): (["#000000"], ["#ff0000"]), ("hidden", "name"): ("hidden", "behind")}
    assert npr("diff", golden, restyled, "--check-style").exit_code == 1


# -------------------------------------------------------------------- nprcli.testing helper

def test_assert_drawings_match_passes_and_fails_with_an_overlay(renders, tmp_path, monkeypatch):
    assert assert_drawings_match(renders / "a.svg", renders / "b.svg").max_deviation == 0  # same bytes
    with pytest.raises(AssertionError, match=r"c\.svg does not match .*b\.svg at 0\.5 px") as err:
        assert_drawings_match(renders / "c.svg", renders / "b.svg")
    assert "c.diff.png" in str(err.value) and (renders / "c.diff.png").stat().st_size > 1000

    import nprcli
    monkeypatch.setenv(DIFF_DIR_ENV, str(tmp_path))
    drawing = nprcli.render(SPOT, style="technical", size=(300, 300), view=(50, 20))
    with pytest.raises(AssertionError, match="largest deviation"):
        assert_drawings_match(drawing, renders / "b.json")
    assert (tmp_path / "b.diff.png").exists() and json.loads((tmp_path / "b.actual.json").read_text())["strokes"]


def test_missing_or_updated_golden_is_written(renders, tmp_path, monkeypatch):
    golden = tmp_path / "sub" / "spot.svg"
    with pytest.warns(GoldenWritten, match="golden written"):
        assert assert_drawings_match(renders / "a.svg", golden) is None
    assert golden.read_bytes() == (renders / "a.svg").read_bytes()
    assert assert_drawings_match((renders / "a.svg").read_bytes(), golden).match
    monkeypatch.setenv(UPDATE_ENV, "1")
    with pytest.warns(GoldenWritten, match="golden written"):
        assert_drawings_match(renders / "c.svg", golden)
    assert golden.read_bytes() == (renders / "c.svg").read_bytes()
