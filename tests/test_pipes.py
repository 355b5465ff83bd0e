"""Shell pipelines and what a render says on stderr, through the installed ``npr`` script:
``-o -`` (standard output), MODEL ``-`` (standard input), -v/-q, the progress line on a
terminal, and the exit codes README.md documents."""

from __future__ import annotations

import io
import json
import os
import pty
import re
import select
import subprocess
import time

import pytest

from tests.support import REPO, assert_one_line_error, npr_command

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
SMALL = ("--size", "160x160", "--view", "30,15")


def run(*args, stdin: bytes = b"", cwd=None, env=None, timeout=120) -> subprocess.CompletedProcess:
    """``npr ARGS`` as a process of its own, bytes in and out (stdout is binary with -o -)."""
    proc = subprocess.run(npr_command() + [str(a) for a in args], input=stdin, capture_output=True,
                          cwd=cwd or REPO, env=env, timeout=timeout)
    proc.stderr = proc.stderr.decode("utf-8", "replace")
    return proc


def run_on_terminal(*args, env_extra: dict, cwd) -> tuple[int, str]:
    """``npr ARGS`` with stderr a pseudo-terminal (stdout a pipe, stdin empty): (exit code,
    everything written to the terminal)."""
    master, slave = pty.openpty()
    env = dict(os.environ, **env_extra)
    proc = subprocess.Popen(npr_command() + [str(a) for a in args], stdin=subprocess.DEVNULL,
                            stdout=subprocess.PIPE, stderr=slave, cwd=cwd, env=env)
    os.close(slave)
    out, deadline = b"", time.monotonic() + 120
    try:
        while time.monotonic() < deadline:
            ready, _, _ = select.select([master], [], [], 1.0)
            if not ready:
                continue
            try:
                chunk = os.read(master, 4096)
            except OSError:   # EIO: the process closed the terminal
                break
            if not chunk:
                break
            out += chunk
    finally:
        os.close(master)
    code = proc.wait(timeout=120)
    assert proc.stdout.read() == b""
    return code, out.decode("utf-8", "replace")


# --------------------------------------------------------------------------- -o - : standard output

@pytest.mark.parametrize("fmt", ["svg", "png", "json"])
def test_standard_output_has_the_bytes_the_file_gets(suzanne_obj, tmp_path, fmt):
    file = tmp_path / f"d.{fmt}"
    assert run("render", suzanne_obj, "-o", file, *SMALL).returncode == 0
    proc = run("render", suzanne_obj, "-o", "-", "--format", fmt, *SMALL, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""
    assert proc.stdout == file.read_bytes()
    assert not (tmp_path / "-").exists()
    if fmt == "png":
        assert proc.stdout.startswith(PNG_SIGNATURE)


def test_standard_output_beside_files_of_other_formats(suzanne_obj, tmp_path):
    svg, js = tmp_path / "d.svg", tmp_path / "d.json"
    proc = run("render", suzanne_obj, "-o", svg, "-o", "-", "-o", js, "--format", "png", *SMALL, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith(PNG_SIGNATURE)
    assert svg.read_text().startswith("<?xml")            # the files keep their extension's format
    assert json.loads(js.read_text())["width"] == 160
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.json", "d.svg"]   # no temporary, no '-'


def test_without_format_standard_output_is_a_usage_error(suzanne_obj, tmp_path):
    proc = run("render", suzanne_obj, "-o", "-", cwd=tmp_path)
    assert_one_line_error(proc, "--format")
    assert proc.returncode == 2
    assert proc.stdout == b"" and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("extra, named", [
    (("-o", "-", "-o", "-"), "once"),
    (("-o", "-", "--stats", "-"), "--stats"),
    (("-o", "-", "--frames", "3", "--orbit"), "frame sequence"),
])
def test_one_drawing_only_on_standard_output(suzanne_obj, tmp_path, extra, named):
    proc = run("render", suzanne_obj, "--format", "svg", *extra, cwd=tmp_path)
    assert_one_line_error(proc, named)
    assert proc.returncode == 2
    assert proc.stdout == b"" and list(tmp_path.iterdir()) == []


def test_a_failed_render_writes_nothing_to_standard_output(tmp_path):
    bad = tmp_path / "junk.obj"
    bad.write_bytes(b"v 0 0 0\nv 1 0 0\nf 1 2 9\n")
    keep = tmp_path / "keep.svg"
    keep.write_bytes(b"<svg>old</svg>")
    proc = run("render", bad, "-o", keep, "-o", "-", "--format", "svg")
    assert_one_line_error(proc, "junk.obj")
    assert proc.stdout == b"" and keep.read_bytes() == b"<svg>old</svg>"


def test_edges_to_standard_output(tmp_path):
    image = REPO / "docs" / "flat-solids.png"
    file = tmp_path / "e.png"
    assert run("edges", image, "-o", file).returncode == 0
    proc = run("edges", image, "-o", "-", "-o", tmp_path / "e.svg", "--format", "png", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == file.read_bytes() and proc.stderr == ""
    assert (tmp_path / "e.svg").read_text().startswith("<?xml")
    assert_one_line_error(run("edges", image, "-o", "-", cwd=tmp_path), "--format")


# --------------------------------------------------------------------------- MODEL - : standard input

def _strokes(doc: dict) -> list:
    return [(s["type"], s["qi"], s["points"]) for s in doc["strokes"]]


def test_model_from_standard_input_draws_as_the_file_does(suzanne_obj, tmp_path):
    env = dict(os.environ, TMPDIR=str(tmp_path))   # where the temporary copy goes: nothing stays
    from_file = run("render", suzanne_obj, "-o", "-", "--format", "json", *SMALL)
    piped = run("render", "-", "--input-format", "obj", "-o", "-", "--format", "json", *SMALL,
                stdin=suzanne_obj.read_bytes(), env=env)
    assert piped.returncode == 0, piped.stderr
    a, b = json.loads(from_file.stdout), json.loads(piped.stdout)
    assert b["meta"]["model"] == "<stdin>"
    assert _strokes(a) == _strokes(b) and len(_strokes(a)) > 10
    assert list(tmp_path.iterdir()) == []


def test_binary_stl_from_standard_input(tmp_path):
    import trimesh
    data = trimesh.creation.box().export(file_type="stl")
    assert data[:5] != b"solid"   # binary STL: the trimesh reader path
    proc = run("info", "-", "--input-format", "STL", "--json", stdin=data)
    assert proc.returncode == 0, proc.stderr
    info = json.loads(proc.stdout)
    assert info["file"] == "<stdin>" and info["faces"] == 12


@pytest.mark.parametrize("args, stdin, named", [
    (("render", "-", "-o", "x.svg"), b"v 0 0 0\n", "--input-format"),
    (("render", "-", "--input-format", "obj", "-o", "x.svg"), b"", "<stdin>: empty input"),
    (("render", "-", "--input-format", "obj", "-o", "x.svg"), b"v a b c\nf 1 2 3\n", "<stdin>: corrupt OBJ"),
    (("render", "-", "--input-format", "stl", "-o", "x.svg"), bytes(80) + (5).to_bytes(4, "little") + bytes(50),
     "<stdin>: truncated STL"),
    (("info", "-", "--input-format", "off"), b"OFF\n3 1 0\n0 0 0\n", "<stdin>: corrupt OFF"),
], ids=["no-format", "empty", "corrupt-obj", "truncated-stl", "corrupt-off"])
def test_bad_standard_input_is_one_line_naming_it(tmp_path, args, stdin, named):
    proc = run(*args, stdin=stdin, cwd=tmp_path)
    assert_one_line_error(proc, named)
    assert proc.returncode == 2
    assert "npr-stdin-" not in proc.stderr and "stdin.obj" not in proc.stderr   # not the temporary's name
    assert list(tmp_path.iterdir()) == []


def test_input_format_is_for_standard_input_only(suzanne_obj, tmp_path):
    proc = run("render", suzanne_obj, "--input-format", "obj", "-o", tmp_path / "x.svg")
    assert_one_line_error(proc, "--input-format")
    assert proc.returncode == 2


def test_the_cli_offers_every_format_the_readers_have():
    from nprcli.cli.app import INPUT_FORMATS
    from nprcli.mesh.stdin import INPUT_FORMATS as READ
    assert sorted(INPUT_FORMATS) == sorted(READ)


# --------------------------------------------------------------------------- -v and -q

STAGE_LINE = re.compile(r"npr: ([a-z_]+) (\d+\.\d{3}) s")


@pytest.mark.parametrize("where", ["group", "command"])
def test_verbose_names_each_stage_as_it_finishes(suzanne_obj, tmp_path, where):
    flag = ("-v", "render") if where == "group" else ("render", "-v")
    stats = tmp_path / "stats.json"
    proc = run(*flag, suzanne_obj, "-o", tmp_path / "d.svg", "--stats", stats, *SMALL)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == b""
    lines = proc.stderr.splitlines()
    assert lines[-1].startswith(f"npr: wrote {tmp_path / 'd.svg'}, {stats} in ")
    staged = [STAGE_LINE.fullmatch(ln) for ln in lines[:-1]]
    assert all(staged), lines
    names = [m.group(1) for m in staged]
    assert names[0] == "load" and "visibility" in names and names.index("visibility") < names.index("strokes")
    assert set(names) == set(json.loads(stats.read_text())["stages"])


def test_quiet_and_verbose_together_is_a_usage_error(suzanne_obj, tmp_path):
    proc = run("render", "-q", "-v", suzanne_obj, "-o", tmp_path / "d.svg")
    assert_one_line_error(proc, "--quiet")
    assert proc.returncode == 2 and not (tmp_path / "d.svg").exists()


def test_verbose_edges_say_what_they_wrote(tmp_path):
    out = tmp_path / "e.svg"
    proc = run("-v", "edges", REPO / "docs" / "flat-solids.png", "-o", out)
    assert proc.returncode == 0, proc.stderr
    assert re.fullmatch(rf"npr: \d+ edge pixels, \d+ polylines; wrote {re.escape(str(out))} in \d+\.\d+ s\n",
                        proc.stderr)


# --------------------------------------------------------------------------- the progress line

def test_progress_line_on_a_terminal_is_rewritten_and_cleared(suzanne_obj, tmp_path):
    code, tty = run_on_terminal("render", suzanne_obj, "-o", tmp_path / "d.svg", *SMALL,
                                env_extra={"NPR_PROGRESS_DELAY": "0"}, cwd=tmp_path)
    assert code == 0, tty
    assert "\n" not in tty                     # one line, rewritten in place
    shown = [s for s in tty.split("\r") if s.strip()]
    assert shown and all(re.fullmatch(r"npr: suzanne\.obj: [a-z_]+ \(\d+ s\) *", s) for s in shown), shown
    assert "npr: suzanne.obj: visibility (" in tty
    assert re.search(r"\r +\r$", tty), repr(tty[-80:])   # cleared at the end


def test_an_error_comes_after_the_cleared_progress_line(tmp_path):
    code, tty = run_on_terminal("render", tmp_path / "nosuch.obj", "-o", tmp_path / "d.svg",
                                env_extra={"NPR_PROGRESS_DELAY": "0"}, cwd=tmp_path)
    assert code == 2
    assert re.search(r"\r +\rnpr: error: \S*nosuch\.obj: no such file\r?\n$", tty), repr(tty)


@pytest.mark.parametrize("flags", [("-q", "render"), ("render", "--quiet")])
def test_quiet_shows_no_progress_on_a_terminal(suzanne_obj, tmp_path, flags):
    code, tty = run_on_terminal(*flags, suzanne_obj, "-o", tmp_path / "d.svg", *SMALL,
                                env_extra={"NPR_PROGRESS_DELAY": "0"}, cwd=tmp_path)
    assert code == 0 and tty == ""


def test_no_progress_when_stderr_is_not_a_terminal(suzanne_obj, tmp_path):
    env = dict(os.environ, NPR_PROGRESS_DELAY="0")
    proc = run("render", suzanne_obj, "-o", tmp_path / "d.svg", *SMALL, env=env)
    assert proc.returncode == 0 and proc.stderr == ""


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def _render_reported(model, tmp_path, stream, **reporter) -> dict:
    from nprcli.progress import ReportingStats, StageReporter
    from nprcli.request import RenderRequest, render

    req = RenderRequest(str(model), [(str(tmp_path / "d.svg"), "svg")], size=(160, 160))
    with StageReporter(stream, label="m: ", **reporter) as rep:
        return render(req, ReportingStats(rep))


def test_reporter_times_add_up_to_the_stats(suzanne_obj, tmp_path):
    stream = io.StringIO()
    stats = _render_reported(suzanne_obj, tmp_path, stream, verbose=True, progress=True, delay=0)
    total: dict[str, float] = {}
    for ln in stream.getvalue().splitlines():   # not a terminal: stage lines only, no progress
        m = STAGE_LINE.fullmatch(ln)
        assert m, ln
        total[m.group(1)] = total.get(m.group(1), 0.0) + float(m.group(2))
    assert total.keys() == stats["stages"].keys()
    for name, seconds in stats["stages"].items():
        assert abs(total[name] - seconds) < 0.002, name


def test_reporter_on_a_terminal_shows_the_running_stage(suzanne_obj, tmp_path):
    stream = _Terminal()
    stats = _render_reported(suzanne_obj, tmp_path, stream, progress=True, delay=0)
    out = stream.getvalue()
    shown = {re.fullmatch(r"npr: m: ([a-z_]+) \(\d+ s\) *", s).group(1) for s in out.split("\r") if s.strip()}
    assert shown <= set(stats["stages"]) and {"load", "visibility", "write_svg"} <= shown
    assert re.search(r"\r +\r$", out)
    quiet = _Terminal()
    _render_reported(suzanne_obj, tmp_path, quiet, progress=False, delay=0)
    assert quiet.getvalue() == ""


def test_progress_delay_from_the_environment():
    from nprcli.progress import PROGRESS_DELAY, progress_delay
    assert progress_delay({"NPR_PROGRESS_DELAY": "0"}) == 0
    assert progress_delay({"NPR_PROGRESS_DELAY": "1.5"}) == 1.5
    assert progress_delay({"NPR_PROGRESS_DELAY": "soon"}) == PROGRESS_DELAY
    assert progress_delay({"NPR_PROGRESS_DELAY": "-1"}) == PROGRESS_DELAY
    assert progress_delay({}) == PROGRESS_DELAY


# --------------------------------------------------------------------------- exit codes

def _documented_codes() -> dict[str, set[int]]:
    """{command: codes} from the table under README.md's "Exit codes"."""
    text = (REPO / "README.md").read_text()
    section = text.split("## Exit codes", 1)[1].split("\n## ", 1)[0]
    rows = {}
    for m in re.finditer(r"^\| `npr ([a-z ]+)` \| (.*) \|$", section, re.M):
        rows[m.group(1).strip()] = {int(c) for c in re.findall(r"\*\*(\d+)\*\*", m.group(2))}
    return rows


def test_every_command_has_its_exit_codes_documented():
    proc = run("--help")
    listing = proc.stdout.decode().split("Commands:", 1)[1]
    commands = {ln.split()[0] for ln in listing.splitlines() if ln.strip()}
    assert {"render", "batch", "edges", "info", "diff", "sheet", "schema", "bench", "style"} <= commands
    documented = _documented_codes()
    assert commands <= documented.keys(), commands - documented.keys()
    assert all({0, 2} <= codes for codes in documented.values()), documented


def test_documented_exit_codes_occur(suzanne_obj, tmp_path):
    documented = _documented_codes()
    junk = tmp_path / "junk.obj"
    junk.write_bytes(b"v 0 0 0\nv x 1 0\nf 1 2 3\n")
    a, b = tmp_path / "a.svg", tmp_path / "b.svg"
    cases = [
        ("render", 0, ("render", suzanne_obj, "-o", a, *SMALL)),
        ("render", 2, ("render", junk, "-o", tmp_path / "j.svg")),                    # bad model file
        ("render", 2, ("render", suzanne_obj, "-o", tmp_path / "s.svg", "--style", "no-such-style")),
        ("render", 2, ("render", suzanne_obj, "-o", tmp_path / "u.svg", "--size", "huge")),   # usage
        ("diff", 0, ("diff", a, a)),
        ("diff", 1, ("diff", a, b)),
        ("style", 2, ("style", "check", junk)),
        ("info", 0, ("info", suzanne_obj)),
        ("info", 2, ("info", junk)),
        ("batch", 3, ("batch", suzanne_obj, junk, "-d", tmp_path / "out", "-j", "1", "--size", "64x64")),
    ]
    assert run("render", suzanne_obj, "-o", b, "--size", "160x160", "--view", "120,40").returncode == 0
    for command, code, args in cases:
        assert code in documented[command], (command, code)
        proc = run(*args)
        assert proc.returncode == code, (args, proc.stderr)
        if code == 2:
            assert proc.stderr.startswith("npr: error:") and "Traceback" not in proc.stderr


# --------------------------------------------------------------------------- the pieces

def test_quiet_silences_python_warnings():
    import warnings

    from nprcli.cli.options import quiet_warnings
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        with quiet_warnings("quiet"):
            warnings.warn("hidden", UserWarning, stacklevel=1)
        with quiet_warnings("normal"):
            warnings.warn("shown", UserWarning, stacklevel=1)
    assert [str(w.message) for w in seen] == ["shown"]


def test_standard_output_is_written_after_the_files_and_never_on_failure(tmp_path):
    from nprcli.output.piped import PipedOutputSet

    target = tmp_path / "a.svg"

    class Stream(io.BytesIO):
        def write(self, data):
            assert target.read_bytes() == b"file"   # the files are in place first
            return super().write(data)

    out = Stream()
    with PipedOutputSet(out) as s:
        s.add(target, b"file")
        s.add("-", b"piped")
        s.commit()
    assert out.getvalue() == b"piped"
    failed = io.BytesIO()
    with pytest.raises(RuntimeError), PipedOutputSet(failed) as s:
        s.add(tmp_path / "b.svg", b"file")
        s.add("-", b"piped")
        raise RuntimeError("the run failed")
    assert failed.getvalue() == b"" and sorted(p.name for p in tmp_path.iterdir()) == ["a.svg"]
