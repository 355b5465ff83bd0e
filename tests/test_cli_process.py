"""The installed ``npr`` script end to end, each call a process of its own: help, one render, one
error. The other CLI tests call the command in process (tests/support.py: ``npr``)."""

from __future__ import annotations

import json
import subprocess
import sys

from tests.support import assert_one_line_error, npr_process

PRECIOUS = b"<svg>previous render, must survive</svg>\n"


def test_help_lists_the_commands():
    proc = npr_process("--help")
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""
    assert proc.stdout.startswith("Usage: npr ")
    commands = proc.stdout.split("Commands:", 1)[1].split()
    assert {"render", "info", "style", "batch", "edges"} <= set(commands), proc.stdout


def test_python_m_nprcli_cli_is_the_same_program():
    proc = subprocess.run([sys.executable, "-m", "nprcli.cli", "--help"], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "Commands:" in proc.stdout and "render" in proc.stdout


def test_render_writes_svg_and_json_and_prints_nothing(suzanne_obj, tmp_path):
    svg, js = tmp_path / "o.svg", tmp_path / "o.json"
    proc = npr_process("render", suzanne_obj, "-o", svg, "-o", js, "--size", "200x200", "--view", "30,15")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == "" and proc.stderr == ""
    text = svg.read_text()
    assert text.startswith("<?xml") and text.rstrip().endswith("</svg>")
    doc = json.loads(js.read_text())
    assert doc["width"] == doc["height"] == 200
    assert any(s["qi"] == 0 for s in doc["strokes"])


def test_bad_model_is_one_line_exit_2(tmp_path):
    model = tmp_path / "junk.obj"
    model.write_bytes(b"hello world\nv a b c\nv 1 2\nf 1 2 3\n")
    out = tmp_path / "out.svg"
    out.write_bytes(PRECIOUS)
    proc = npr_process("render", model, "-o", out)
    assert_one_line_error(proc, "junk.obj")
    assert proc.returncode == 2
    assert proc.stdout == ""
    assert out.read_bytes() == PRECIOUS


def test_usage_error_exit_2(tmp_path):
    proc = npr_process("render", tmp_path / "m.obj", "-o", tmp_path / "o.svg", "--size", "huge")
    assert proc.returncode == 2
    assert proc.stdout == ""
    assert "--size" in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "o.svg").exists()
