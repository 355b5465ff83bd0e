"""npr batch -q / -v: errors only, or a line per input even off a terminal."""

from __future__ import annotations

import shutil

from support import DATA, npr


def _models(tmp_path):
    src = sorted(DATA.glob("*.obj"))[:1]
    assert src, "tests/data has an OBJ"
    folder = tmp_path / "in"
    folder.mkdir()
    shutil.copy(src[0], folder / "good.obj")
    (folder / "bad.obj").write_text("v 0 0 0\nf 1 2 3\n")
    return folder


def test_quiet_batch_prints_only_failures(tmp_path):
    res = npr("batch", _models(tmp_path), "-d", tmp_path / "out", "-q")
    assert res.exit_code == 3
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert lines and all("failed" in ln for ln in lines), res.stderr
    assert "rendered" not in res.stderr
    (tmp_path / "b").mkdir()
    res = npr("-q", "batch", _models(tmp_path / "b"), "-d", tmp_path / "out2")
    assert "rendered" not in res.stderr and "bad.obj" in res.stderr


def test_verbose_batch_reports_each_input(tmp_path):
    res = npr("batch", _models(tmp_path), "-d", tmp_path / "out", "-v")
    assert res.exit_code == 3
    assert "good.obj ok" in res.stderr and "rendered 1" in res.stderr
