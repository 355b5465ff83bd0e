"""Simulate only what the style calls for: `--stats` shows which stages and modifiers ran."""

import json

import pytest

from tests.support import DATA, npr

OPTIONAL_COUNTS = ("lighting_evaluations", "depth_evaluations", "random_streams")


def stats_for(tmp_path, style_text=None, *args):
    cmd = ["render", str(DATA / "suzanne.obj"), "-o", str(tmp_path / "o.svg"), "--size", "300x300",
           "--stats", "-", *args]
    if style_text is not None:
        style = tmp_path / "s.yaml"
        style.write_text(style_text)
        cmd += ["--style", str(style)]
    r = npr(*cmd)
    assert r.exit_code == 0, r.stderr
    return json.loads(r.stdout)


def test_plain_style_runs_no_optional_stage(tmp_path):
    s = stats_for(tmp_path)
    for name in OPTIONAL_COUNTS:
        assert name not in s["counts"], name
    assert s["counts"]["strokes_hidden"] == 0          # nothing asked for hidden strokes
    assert "gbuffer" not in s["stages"]                # no fill, no image-space method
    assert not any(k.startswith("fill_") for k in s["stages"])
    assert "rays_gbuffer" not in s["counts"]
    assert s["counts"]["rays"] == s["counts"]["rays_visibility"] + s["counts"].get("rays_cusp_bisection", 0)


@pytest.mark.parametrize("modifier, expect", [
    ("lighting: {direction: [0, 1, 1], mode: thickness}", "lighting_evaluations"),
    ("distance: {thickness: [1.0, 0.3]}", "depth_evaluations"),
    ("jitter: {amplitude: 1.0}", "random_streams"),
])
def test_each_modifier_switches_on_exactly_its_data(tmp_path, modifier, expect):
    s = stats_for(tmp_path, f"line_sets:\n  - name: a\n    {modifier}\n")
    assert s["counts"].get(expect, 0) > 0
    for other in OPTIONAL_COUNTS:
        if other != expect:
            assert other not in s["counts"], other
    assert s["counts"]["strokes_hidden"] == 0


def test_hidden_line_set_builds_hidden_strokes(tmp_path):
    s = stats_for(tmp_path, "line_sets:\n  - name: v\n  - name: h\n    select: {visibility: hidden}\n")
    assert s["counts"]["strokes_hidden"] > 0


def test_creases_only_when_selected(tmp_path):
    without = stats_for(tmp_path, None, "--lines", "contour")
    with_ = stats_for(tmp_path, None, "--lines", "contour,crease")
    assert without["counts"].get("crease_segments", 0) == 0
    assert with_["counts"]["crease_segments"] > 0
