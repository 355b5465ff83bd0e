"""Faults and bad invocations: outputs are replaced as a set or not at all, Ctrl-C is one line
(exit 130), usage errors are one ``npr: error:`` line (exit 2) in every command, and the batch
trusts, names and connects safely (issue 17)."""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import click
import pytest

from nprcli.batch import MESH_EXTS
from nprcli.errors import NprError
from nprcli.output.atomic import OutputSet, write_set
from tests.support import MODELS, REPO, assert_one_line_error, npr, npr_command

SPOT = MODELS / "spot.obj"
SIZE = "96x96"


def old_outputs(folder: Path, *names: str) -> dict[Path, bytes]:
    """Write recognisable 'previous run' files; returns {path: bytes}."""
    files = {}
    for name in names:
        path = folder / name
        path.write_bytes(f"old {name}, must survive\n".encode())
        files[path] = path.read_bytes()
    return files


def assert_untouched(files: dict[Path, bytes]) -> None:
    for path, data in files.items():
        assert path.read_bytes() == data, f"{path} was replaced"


def temporaries(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.rglob("*.tmp"))


def drawings(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if not p.name.startswith("."))


# ------------------------------------------------------------- outputs replaced as a set ---

def test_a_missing_output_folder_fails_before_any_output_is_replaced(tmp_path):
    old = old_outputs(tmp_path, "a.svg")
    res = npr("render", SPOT, "-o", tmp_path / "a.svg", "-o", tmp_path / "missing" / "x.png", "--size", SIZE)
    assert res.exit_code == 2
    assert_one_line_error(res, "missing")
    assert_untouched(old)
    assert temporaries(tmp_path) == []


def test_a_failure_while_writing_leaves_every_old_output(tmp_path, monkeypatch):
    from nprcli.drawing import Drawing

    def broken_png(self):
        raise NprError("a.png: the encoder failed")

    old = old_outputs(tmp_path, "a.svg", "a.png", "a.json")
    monkeypatch.setattr(Drawing, "to_png", broken_png)       # the SVG is staged already when it fails
    res = npr("render", SPOT, *(a for n in ("a.svg", "a.png", "a.json") for a in ("-o", tmp_path / n)),
              "--size", SIZE)
    assert_one_line_error(res, "a.png")
    assert_untouched(old)
    assert temporaries(tmp_path) == []


def test_a_sequence_is_one_set(tmp_path, monkeypatch):
    """A frame sequence is replaced as a whole: a failure in the last frame keeps every old frame."""
    import nprcli.request as request

    old = old_outputs(tmp_path, "f-0000.svg", "f-0001.svg", "f-0002.svg")
    real, calls = request.draw_view, []

    def fail_on_third(*args, **kwargs):
        calls.append(1)
        if len(calls) == 3:
            raise NprError("spot.obj: frame 2 failed")
        return real(*args, **kwargs)

    monkeypatch.setattr(request, "draw_view", fail_on_third)
    res = npr("render", SPOT, "-o", tmp_path / "f.svg", "--frames", "3", "--orbit", "--size", SIZE)
    assert_one_line_error(res, "frame 2")
    assert_untouched(old)
    assert temporaries(tmp_path) == []
    monkeypatch.setattr(request, "draw_view", real)
    npr("render", SPOT, "-o", tmp_path / "f.svg", "--frames", "3", "--orbit", "--size", SIZE, check=True)
    assert all(p.read_bytes() != data for p, data in old.items())


def test_the_stats_file_is_checked_first_and_written_with_the_set(tmp_path):
    old = old_outputs(tmp_path, "a.svg")
    res = npr("render", SPOT, "-o", tmp_path / "a.svg", "--stats", tmp_path / "no" / "s.json", "--size", SIZE)
    assert_one_line_error(res, "s.json")
    assert_untouched(old)
    npr("render", SPOT, "-o", tmp_path / "a.svg", "--stats", tmp_path / "s.json", "--size", SIZE, check=True)
    assert json.loads((tmp_path / "s.json").read_text())["counts"]["faces"] > 0


@pytest.mark.parametrize("bad", ["folder", "twice"])
def test_unwritable_or_repeated_outputs_are_refused_before_work(tmp_path, bad):
    old = old_outputs(tmp_path, "a.svg")
    (tmp_path / "d.png").mkdir()
    second = tmp_path / ("d.png" if bad == "folder" else "a.svg")
    res = npr("render", SPOT, "-o", tmp_path / "a.svg", "-o", second, "--size", SIZE)
    assert res.exit_code == 2
    assert_one_line_error(res, str(second.name))
    assert_untouched(old)


def test_a_format_that_contradicts_the_extension_is_an_error(tmp_path):
    res = npr("render", SPOT, "-o", tmp_path / "x.png", "--format", "svg", "--size", SIZE)
    assert res.exit_code == 2
    assert_one_line_error(res, "x.png")
    assert "contradicts" in res.stderr and not (tmp_path / "x.png").exists()
    # an extension that names no format takes the one asked for
    npr("render", SPOT, "-o", tmp_path / "x.drawing", "--format", "svg", "--size", SIZE, check=True)
    assert (tmp_path / "x.drawing").read_text().startswith("<?xml")


def test_write_set_replaces_all_or_none(tmp_path):
    a, b = tmp_path / "a.txt", tmp_path / "b.txt"
    a.write_bytes(b"old a")
    with pytest.raises(NprError, match="does not exist"):
        write_set([(a, b"new a"), (tmp_path / "no" / "c.txt", b"c")])
    assert a.read_bytes() == b"old a" and temporaries(tmp_path) == []
    with OutputSet() as out:
        out.add(a, b"new a")
        out.add(b, b"new b")
        assert a.read_bytes() == b"old a" and not b.exists()      # nothing lands before commit
        out.commit()
    assert a.read_bytes() == b"new a" and b.read_bytes() == b"new b" and temporaries(tmp_path) == []
    with OutputSet() as out:                                       # left uncommitted: discarded
        out.add(a, b"newer a")
    assert a.read_bytes() == b"new a" and temporaries(tmp_path) == []


# ------------------------------------------------------------------------------ Ctrl-C ---

def test_ctrl_c_exits_130_with_one_line_and_leaves_old_outputs(tmp_path):
    names = ("a.svg", "a.png", "a.json")
    old = old_outputs(tmp_path, *names)
    cmd = npr_command() + ["render", str(MODELS / "nefertiti.obj"), "--style", "hatch",
                           *(a for n in names for a in ("-o", str(tmp_path / n)))]
    # SIGINT is ignored in jobs a shell starts in the background: the child gets its default back
    proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        # wait until the SVG is staged: the PNG is being encoded, the old files still in place
        deadline = time.monotonic() + 120
        while not list(tmp_path.glob(".a.svg.*.tmp")):
            assert proc.poll() is None, f"the render ended before it was interrupted: {proc.communicate()}"
            assert time.monotonic() < deadline, "no staged output appeared"
            time.sleep(0.01)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 130, err
    assert err == "npr: interrupted\n" and out == ""
    assert_untouched(old)
    assert temporaries(tmp_path) == []


def test_ctrl_c_in_process_is_one_line(tmp_path, monkeypatch):
    import nprcli.request as request

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(request, "draw_view", interrupted)
    res = npr("render", SPOT, "-o", tmp_path / "a.svg", "--size", SIZE)
    assert res.exit_code == 130 and res.stderr == "npr: interrupted\n"


# ------------------------------------------------------------------------- usage errors ---

USAGE_ERRORS = [
    (["render", SPOT, "-o", "a.svg", "--size", "0x0"], "--size"),
    (["render", SPOT, "-o", "a.svg", "--sise", "9x9"], "(Did you mean one of: '--seed', '--size'"),
    (["render"], "Missing argument 'MODEL'"),
    (["render", SPOT], "'-o' / '--output'"),
    (["info"], "Missing argument 'MODEL'"),
    (["info", SPOT, "--jsn"], "Did you mean '--json'?"),
    (["style", "chek"], "'check'"),
    (["style", "show"], "Missing argument 'NAME'"),
    (["bench", "accuracy", "--quik"], "Did you mean '--quick'?"),
    (["batch"], "Missing argument 'INPUTS...'"),
    (["batch", SPOT, "--out-dir", "o", "--jobs", "0"], "--jobs"),
    (["edges"], "Missing argument 'IMAGE'"),
    (["edges", "x.png", "-o", "y.png", "--treshold", "1"], "--threshold"),
    (["rendr", SPOT], "Did you mean 'render'?"),
    (["--bogus"], "--bogus"),
]


@pytest.mark.parametrize("args,says", USAGE_ERRORS, ids=[" ".join(map(str, a[:1] + a[2:3])) or "npr"
                                                         for a, _ in USAGE_ERRORS])
def test_usage_errors_are_one_line_in_every_command(tmp_path, args, says):
    res = npr(*args, cwd=tmp_path)
    assert res.exit_code == 2
    assert res.stdout == ""
    lines = res.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("npr: error: "), res.stderr
    assert says in lines[0], lines[0]
    assert list(tmp_path.iterdir()) == []


def test_usage_errors_of_commands_run_on_their_own(tmp_path):
    from nprcli.cli.batch import batch
    from nprcli.cli.edges import edges

    for command, args in ((edges, ["x.png", "-o", "y.png", "--sigma", "-1"]), (batch, ["--oops"])):
        res = npr(*args, command=command, cwd=tmp_path)
        assert res.exit_code == 2 and res.stderr.count("\n") == 1 and res.stderr.startswith("npr: error: ")


def test_help_is_unchanged():
    from nprcli.cli import main

    plain = click.Group(main.name, commands=main.commands, params=main.params, help=main.help)   # click's own
    for path in ([], ["render"], ["batch"], ["style", "check"], ["edges"]):
        res, expected = npr(*path, "--help"), npr(*path, "--help", command=plain)
        assert res.exit_code == expected.exit_code == 0 and res.stderr == ""
        assert res.stdout == expected.stdout and res.stdout.startswith("Usage: ")
    bare, expected = npr(), npr(command=plain)     # a group without a command: its help, exit 2
    assert bare.exit_code == expected.exit_code == 2
    assert bare.stderr == expected.stderr and bare.stderr.startswith("Usage: ")


# -------------------------------------------------------------------------------- batch ---

def batch(*args, cwd=None):
    return npr("batch", *args, "--size", SIZE, "-j", "1", cwd=cwd)


def test_skip_existing_trusts_only_complete_outputs_from_the_same_recipe(tmp_path):
    models, out = tmp_path / "m", tmp_path / "out"
    models.mkdir()
    shutil.copy(SPOT, models / "spot.obj")
    shutil.copy(MODELS / "suzanne.obj", models / "suzanne.obj")

    def run(*extra):
        res = batch(models, "--out-dir", out, "--skip-existing", "--format", "svg,png", *extra)
        assert res.exit_code == 0, res.stderr
        return res.stderr.splitlines()[0]

    assert run() == "rendered 2, skipped 0, failed 0"
    record = json.loads((out / ".spot-default.svg.npr.json").read_text())
    assert set(record) == {"npr", "made_from", "sha256"}
    assert run() == "rendered 0, skipped 2, failed 0"
    (out / "spot-default.png").write_bytes(b"")                      # empty
    assert run() == "rendered 1, skipped 1, failed 0"
    with open(out / "suzanne-default.svg", "ab") as fh:                # edited
        fh.write(b"<!-- touched -->")
    assert run() == "rendered 1, skipped 1, failed 0"
    (out / ".spot-default.svg.npr.json").unlink()                   # no record (npr render, older npr)
    assert run() == "rendered 1, skipped 1, failed 0"
    with open(models / "spot.obj", "a") as fh:                       # the input changed
        fh.write("# edited\n")
    assert run() == "rendered 1, skipped 1, failed 0"
    assert run("--seed", "4") == "rendered 2, skipped 0, failed 0"    # a flag changed
    assert run("--seed", "4") == "rendered 0, skipped 2, failed 0"


def test_skip_existing_sees_a_changed_style(tmp_path):
    out = tmp_path / "out"
    style = tmp_path / "mine.yaml"
    style.write_text("name: mine\nline_sets:\n  - color: black\n")
    assert batch(SPOT, "--out-dir", out, "--style", style).exit_code == 0
    skipped = batch(SPOT, "--out-dir", out, "--style", style, "--skip-existing")
    assert skipped.stderr.startswith("rendered 0, skipped 1")
    style.write_text("name: mine\nline_sets:\n  - color: red\n")
    again = batch(SPOT, "--out-dir", out, "--style", style, "--skip-existing")
    assert again.stderr.startswith("rendered 1, skipped 0"), again.stderr


def test_the_default_name_never_collides(tmp_path):
    out = tmp_path / "out"
    res = batch(MODELS / "fertility.obj", MODELS / "fertility.off", MODELS / "spot.obj", "--out-dir", out)
    assert res.exit_code == 0, res.stderr
    assert drawings(out) == ["fertility-obj-default.svg", "fertility-off-default.svg", "spot-default.svg"]
    assert res.stderr.splitlines()[0] == ("rendered 3, skipped 0, failed 0; names kept apart: the extension "
                                          "added to 2 (fertility-obj-default.svg, fertility-off-default.svg)")
    # the same name in two folders: the folder is added
    for folder in ("a", "b"):
        (tmp_path / folder).mkdir()
        shutil.copy(SPOT, tmp_path / folder / "spot.obj")
    res = batch(tmp_path / "a", tmp_path / "b", "--out-dir", tmp_path / "o2")
    assert res.exit_code == 0, res.stderr
    assert drawings(tmp_path / "o2") == ["a-spot-default.svg", "b-spot-default.svg"]
    assert "the folder added to 2" in res.stderr


def test_the_whole_shared_models_folder_renders(tmp_path):
    res = npr("batch", MODELS, "--out-dir", tmp_path / "out", "--size", "48x48", "-j", "2")
    assert res.exit_code == 0, res.stderr
    assert len(drawings(tmp_path / "out")) == len([p for p in MODELS.iterdir() if p.suffix in MESH_EXTS])


def test_the_ext_field(tmp_path):
    res = batch(MODELS / "fertility.obj", MODELS / "fertility.off", "--out-dir", tmp_path, "--name", "{ext}/{stem}")
    assert res.exit_code == 0, res.stderr
    assert (tmp_path / "obj" / "fertility.svg").exists() and (tmp_path / "off" / "fertility.svg").exists()
    assert "names kept apart" not in res.stderr


@pytest.mark.parametrize("template", ["{stem.__class__}", "{stem[0]}", "{stem!r}", "{index:{stem}}",
                                      "{0}", "{colour}"])
def test_template_fields_are_plain_names(tmp_path, template):
    res = batch(SPOT, "--out-dir", tmp_path / "out", "--name", template)
    assert res.exit_code == 2
    assert_one_line_error(res, template)
    assert not (tmp_path / "out").exists()


def test_a_format_spec_is_fine(tmp_path):
    res = batch(SPOT, "--out-dir", tmp_path, "--name", "{index:03d}-{stem:.2}")
    assert res.exit_code == 0, res.stderr
    assert drawings(tmp_path) == ["000-sp.svg"]


def test_the_manifest_folder_is_created_like_the_out_dir(tmp_path):
    res = batch(SPOT, "--out-dir", "out/", "--manifest", "out/m.jsonl", cwd=tmp_path)
    assert res.exit_code == 0, res.stderr
    assert json.loads((tmp_path / "out" / "m.jsonl").read_text())["status"] == "ok"
    res = batch(SPOT, "--out-dir", "o2", "--manifest", "logs/run/m.jsonl", cwd=tmp_path)
    assert res.exit_code == 0 and (tmp_path / "logs" / "run" / "m.jsonl").exists()
    (tmp_path / "file").write_text("")
    res = batch(SPOT, "--out-dir", "o3", "--manifest", "file/m.jsonl", cwd=tmp_path)
    assert res.exit_code == 2
    assert_one_line_error(res, "m.jsonl")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize("listening", [False, True], ids=["nothing-listening", "silent-listener"])
def test_a_scheduler_that_does_not_answer_fails_within_seconds(tmp_path, listening):
    pytest.importorskip("distributed")
    server = socket.socket()
    server.bind(("127.0.0.1", 0 if listening else _free_port()))
    if listening:
        server.listen(8)                    # accepts connections, never answers
    address = f"tcp://127.0.0.1:{server.getsockname()[1]}"
    if not listening:
        server.close()
    try:
        t0 = time.monotonic()
        res = batch(SPOT, "--out-dir", tmp_path / "out", "--scheduler", address)
        seconds = time.monotonic() - t0
    finally:
        server.close()
    assert res.exit_code == 2
    assert_one_line_error(res, address)
    assert seconds < 10, seconds
    assert not list((tmp_path / "out").glob("*.svg"))


def test_a_scheduler_fails_cleanly_in_a_process_of_its_own(tmp_path):
    """No traceback from the Client at exit either (an in-process run never exits)."""
    pytest.importorskip("distributed")
    address = f"tcp://127.0.0.1:{_free_port()}"
    proc = subprocess.run([sys.executable, "-m", "nprcli.cli", "batch", str(SPOT), "--out-dir", str(tmp_path),
                           "--scheduler", address], cwd=REPO, capture_output=True, text=True, timeout=60,
                          env={**os.environ, "PYTHONWARNINGS": "ignore"})
    assert proc.returncode == 2
    assert_one_line_error(proc, address)
