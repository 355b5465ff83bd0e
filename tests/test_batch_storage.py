"""``npr batch`` with fsspec URLs: memory:// round trips (inputs and outputs), missing backends,
retried writes, the manifest written as inputs finish (kept by a killed run), the progress ETA."""

from __future__ import annotations

import io
import json
import os
import shutil
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pytest

fsspec = pytest.importorskip("fsspec")  # a test dependency (pyproject [test] extra)
from fsspec.implementations.memory import MemoryFileSystem  # noqa: E402

from nprcli import batch as b, storage  # noqa: E402
from nprcli.manifest import KEYS  # noqa: E402
from tests.support import MODELS, REPO, npr  # noqa: E402

SIZE = "160x160"


def batch(*args):
    return npr("batch", *args, "--size", SIZE)


@pytest.fixture
def bucket() -> str:
    """A fresh memory:// folder, removed afterwards."""
    root = f"memory://npr-test-{uuid.uuid4().hex[:8]}"
    yield root
    fs = fsspec.filesystem("memory")
    if fs.exists(root):
        fs.rm(root, recursive=True)


def local_run(good: Path, out: Path, *extra) -> dict[str, bytes]:
    res = batch(good, "--out-dir", out, "-j", "1", *extra)
    assert res.exit_code == 0, res.stderr
    return {p.name: p.read_bytes() for p in sorted(out.iterdir()) if not p.name.startswith(".")}


def objects(url: str) -> dict[str, bytes]:
    """{name: bytes} of every object below ``url`` (hidden names too)."""
    fs, root = fsspec.core.url_to_fs(url)
    return {p[len(root):].lstrip("/"): fs.cat_file(p) for p in fs.find(root)}


# ------------------------------------------------------------------- URLs ---

def test_outputs_to_memory_match_a_local_run(good, tmp_path, bucket):
    want = local_run(good, tmp_path / "local", "--format", "svg,png")
    out, man = f"{bucket}/drawings", f"{bucket}/logs/run.jsonl"
    res = batch(good, "--out-dir", out, "-j", "1", "--format", "svg,png", "--manifest", man)
    assert res.exit_code == 0, res.stderr
    assert "rendered 2, skipped 0, failed 0" in res.stderr
    got = objects(out)
    assert {n: d for n, d in got.items() if not n.startswith(".")} == want
    assert sorted(n for n in got if n.startswith(".")) == sorted(f".{n}.npr.json" for n in want)
    assert not any(n.endswith(".tmp") for n in got)
    recs = [json.loads(ln) for ln in objects(f"{bucket}/logs")["run.jsonl"].decode().splitlines()]
    assert [Path(r["input"]).name for r in recs] == ["spot.obj", "suzanne.obj"]
    assert recs[0]["outputs"] == [f"{out}/spot-default.svg", f"{out}/spot-default.png"]
    assert all(tuple(r) == KEYS and r["status"] == "ok" for r in recs)
    assert not (tmp_path / "memory:").exists() and not Path(REPO / "memory:").exists()
    # the records beside the objects make a second run skip them
    again = batch(good, "--out-dir", out, "-j", "1", "--format", "svg,png", "--skip-existing")
    assert again.exit_code == 0 and "rendered 0, skipped 2, failed 0" in again.stderr, again.stderr


def test_inputs_from_memory_match_local_inputs(good, tmp_path, bucket):
    want = local_run(good, tmp_path / "local")
    fs = fsspec.filesystem("memory")
    for p in good.iterdir():
        fs.pipe_file(f"{bucket}/in/{p.name}", p.read_bytes())
    fs.pipe_file(f"{bucket}/in/.hidden/x.obj", b"v 0 0 0\n")
    fs.pipe_file(f"{bucket}/in/notes.txt", b"not a mesh\n")
    for inputs in ([f"{bucket}/in"], [f"{bucket}/in/*.obj"], [f"{bucket}/in/spot.obj", f"{bucket}/in/suzanne.obj"]):
        out = tmp_path / f"from-memory-{len(os.listdir(tmp_path))}"
        res = batch(*inputs, "--out-dir", out, "-j", "1", "--manifest", out / "m.jsonl")
        assert res.exit_code == 0, (inputs, res.stderr)
        assert {n: (out / n).read_bytes() for n in want} == want
        recs = [json.loads(ln) for ln in (out / "m.jsonl").read_text().splitlines()]
        assert [r["input"] for r in recs] == [f"{bucket}/in/spot.obj", f"{bucket}/in/suzanne.obj"]
    assert not list(Path(os.environ.get("TMPDIR", "/tmp")).glob("npr-in-*/suzanne.obj"))


def test_a_bad_input_url_names_the_url(tmp_path, bucket):
    fs = fsspec.filesystem("memory")
    fs.pipe_file(f"{bucket}/in/broken.obj", b"v 1 2 oops\nf 1 2 x\n")
    fs.pipe_file(f"{bucket}/in/spot.obj", (MODELS / "spot.obj").read_bytes())
    res = batch(f"{bucket}/in", "--out-dir", tmp_path / "out", "-j", "1")
    assert res.exit_code == 3, res.stderr
    failed = [ln for ln in res.stderr.splitlines() if "failed:" in ln]
    assert len(failed) == 1 and f"{bucket}/in/broken.obj: corrupt OBJ" in failed[0], res.stderr
    assert "npr-in-" not in res.stderr                      # not the temporary copy's path
    missing = batch(f"{bucket}/in/nope.obj", "--out-dir", tmp_path / "out", "-j", "1")
    assert missing.exit_code == 2 and f"{bucket}/in/nope.obj: no such file or folder" in missing.stderr


@pytest.mark.parametrize("url, package", [("s3://bucket/out", "s3fs"), ("gs://bucket/out", "gcsfs")])
def test_a_url_without_its_backend_is_one_line_and_makes_no_folder(tmp_path, url, package):
    try:
        __import__(package)
        pytest.skip(f"{package} is installed")
    except ImportError:
        pass
    work = tmp_path / "work"
    work.mkdir()
    for args in (["--out-dir", url], ["--out-dir", "out", "--manifest", url + "/m.jsonl"]):
        res = npr("batch", MODELS / "suzanne.obj", *args, cwd=work)
        assert res.exit_code == 2, res.stderr
        lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
        assert len(lines) == 1 and lines[0].startswith("npr: error:") and url in lines[0], res.stderr
        assert f"needs the {package} package" in lines[0]
    res = npr("batch", url + "/models/", "--out-dir", "out", cwd=work)
    assert res.exit_code == 2 and package in res.stderr and len(res.stderr.strip().splitlines()) == 1
    assert list(work.iterdir()) == []                      # no ./s3:/bucket/out, no out/


def test_unknown_scheme_and_in_memory_with_workers_are_usage_errors(good, tmp_path, bucket):
    res = batch(good, "--out-dir", "nope://x/out")
    assert res.exit_code == 2 and "unknown URL scheme 'nope://'" in res.stderr, res.stderr
    res = batch(good, "--out-dir", f"{bucket}/out", "-j", "2")
    assert res.exit_code == 2 and "this process only" in res.stderr, res.stderr
    assert not objects(bucket)


def test_file_urls_are_local_paths(good, tmp_path):
    want = local_run(good, tmp_path / "local")
    res = batch(f"file://{good}", "--out-dir", f"file://{tmp_path}/viaurl", "-j", "1",
                "--manifest", f"file://{tmp_path}/m.jsonl")
    assert res.exit_code == 0, res.stderr
    assert {n: (tmp_path / "viaurl" / n).read_bytes() for n in want} == want
    assert len((tmp_path / "m.jsonl").read_text().splitlines()) == 2


def test_url_names_and_collisions():
    assert storage.join("s3://b/out/", "a/x.svg") == "s3://b/out/a/x.svg"
    assert storage.normalize("memory://b/in/../x.obj") == "memory://b/x.obj"
    assert storage.parent_name("gs://b/models/spot.obj") == "models"
    assert b.sidecar_path("s3://b/out/x.svg") == "s3://b/out/.x.svg.npr.json"
    assert storage.localize("file:///a/b") == "/a/b" and storage.localize("s3://a") == "s3://a"
    jobs = b.plan(["s3://b/m/spot.obj", "s3://b/n/spot.obj"], "s3://b/out", None, "ink", ["svg"])
    assert [j.outputs[0][0] for j in jobs] == ["s3://b/out/m-spot-ink.svg", "s3://b/out/n-spot-ink.svg"]
    with pytest.raises(b.NprError, match="leaves the output folder"):
        b.plan(["s3://b/m/spot.obj"], "s3://b/out", "../{stem}", "ink", ["svg"])
    with pytest.raises(b.NprError, match="collision"):
        b.plan(["s3://b/m/spot.obj", "s3://b/n/spot.obj"], "s3://b/out", "{stem}", "ink", ["svg"])


# ---------------------------------------------------------------- retries ---

class FlakyFS(MemoryFileSystem):
    """A memory filesystem of its own (``flaky://``) whose writes fail as told: the first
    ``fail_first`` writes raise ``error``."""

    protocol = "flaky"
    store: dict = {}
    pseudo_dirs = [""]
    fail_first = 0
    error: type = ConnectionError
    writes: list = []

    def pipe_file(self, path, value, **kwargs):
        FlakyFS.writes.append(path)
        if len(FlakyFS.writes) <= FlakyFS.fail_first:
            raise FlakyFS.error(f"injected failure writing {path}")
        return super().pipe_file(path, value, **kwargs)


@pytest.fixture
def flaky(monkeypatch):
    fsspec.register_implementation("flaky", FlakyFS, clobber=True)
    monkeypatch.setattr(storage, "RETRY_BACKOFF", 0.01)
    FlakyFS.store.clear()
    FlakyFS.writes = []
    yield FlakyFS
    FlakyFS.store.clear()


def test_a_failed_first_write_is_retried(good, tmp_path, flaky):
    want = local_run(good, tmp_path / "local")
    flaky.fail_first, flaky.error = 1, ConnectionError
    res = batch(good, "--out-dir", "flaky://bucket/out", "-j", "1")
    assert res.exit_code == 0, res.stderr
    got = objects("flaky://bucket/out")
    assert {n: d for n, d in got.items() if not n.startswith(".")} == want
    assert not any(n.endswith(".tmp") for n in got)        # written to a temporary name, then moved
    assert flaky.writes[0] == flaky.writes[1] and flaky.writes[0].endswith(".tmp")


@pytest.mark.parametrize("error, calls", [(TimeoutError, storage.RETRY_ATTEMPTS), (PermissionError, 1)])
def test_a_write_that_keeps_failing_fails_its_input_and_leaves_nothing(good, tmp_path, flaky, error, calls):
    flaky.fail_first, flaky.error = 10 ** 6, error
    res = batch(good / "spot.obj", "--out-dir", "flaky://bucket/out", "-j", "1")
    assert res.exit_code == 3, res.stderr
    assert "flaky://bucket/out/spot-default.svg: cannot write output" in res.stderr
    assert len(flaky.writes) == calls                      # transient errors retried, a refusal not
    assert objects("flaky://bucket") == {}                 # no object, no temporary


def test_retry_only_transient_errors(monkeypatch):
    monkeypatch.setattr(storage, "RETRY_BACKOFF", 0.0)
    for exc, tries in [(ConnectionResetError, 3), (TimeoutError, 3), (OSError, 3), (FileNotFoundError, 1),
                       (PermissionError, 1), (ValueError, 1)]:
        calls = []

        def fail():
            calls.append(1)
            raise exc("x")

        with pytest.raises(exc):
            storage.retry(fail)
        assert len(calls) == tries, exc
    calls = []

    def flaky_once():
        calls.append(1)
        if len(calls) == 1:
            raise ConnectionResetError("reset")
        return "ok"

    assert storage.retry(flaky_once) == "ok" and len(calls) == 2


# --------------------------------------------------------------- manifest ---

def test_a_killed_batch_keeps_the_line_of_every_finished_input(tmp_path):
    models = tmp_path / "models"
    models.mkdir()
    for i in range(8):
        shutil.copy(MODELS / "spot.obj", models / f"spot{i}.obj")
    out, man = tmp_path / "out", tmp_path / "m.jsonl"
    proc = subprocess.Popen([sys.executable, "-m", "nprcli.cli", "batch", str(models), "--out-dir", str(out),
                             "--manifest", str(man), "-j", "1", "--size", "400x400", "--format", "svg,png"],
                            cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 240
        while time.monotonic() < deadline and proc.poll() is None:
            if man.exists() and man.read_text().count("\n") >= 2:
                break
            time.sleep(0.005)
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait(timeout=60)
        proc.stderr.close()
    assert proc.returncode == -signal.SIGKILL
    recs = [json.loads(ln) for ln in man.read_text().splitlines()]   # every line whole
    assert 2 <= len(recs) < 8
    assert all(tuple(r) == KEYS and r["status"] == "ok" for r in recs)
    lined = {Path(r["input"]).stem for r in recs}
    for r in recs:
        assert all(Path(p).exists() for p in r["outputs"])
    drawn = {p.name.split("-")[0] for p in out.glob("*.png")}
    assert lined <= drawn and len(drawn - lined) <= 1       # at most the input whose line was being written


def test_a_finished_manifest_is_in_input_order_whatever_finished_first(tmp_path):
    models = tmp_path / "models"
    models.mkdir()
    shutil.copy(MODELS / "stanford-bunny.obj", models / "a-bunny.obj")  # the slowest, first in order
    for name in ("b-suzanne", "c-suzanne", "d-suzanne"):
        shutil.copy(MODELS / "suzanne.obj", models / f"{name}.obj")
    man = tmp_path / "m.jsonl"
    res = batch(models, "--out-dir", tmp_path / "out", "-j", "2", "--manifest", man)
    assert res.exit_code == 0, res.stderr
    assert [Path(json.loads(ln)["input"]).stem for ln in man.read_text().splitlines()] == \
        ["a-bunny", "b-suzanne", "c-suzanne", "d-suzanne"]


def test_an_error_before_any_work_leaves_an_old_manifest(tmp_path):
    man = tmp_path / "m.jsonl"
    man.write_text('{"old": 1}\n')
    res = batch(MODELS / "suzanne.obj", "--out-dir", tmp_path / "out", "--manifest", man,
                "--scheduler", "tcp://127.0.0.1:1")
    assert res.exit_code == 2
    assert man.read_text() == '{"old": 1}\n'


# --------------------------------------------------------------- progress ---

class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def rec(name: str, seconds: float, status: str = "ok") -> dict:
    return {"input": f"models/{name}", "status": status, "seconds": seconds}


def test_progress_eta_median_times_left_over_workers():
    plain = io.StringIO()
    bar = b.Progress(plain)
    bar.set_workers(2)
    bar(1, 10, rec("a.obj", 0.0, "skipped"))             # skipped: no time, no ETA yet
    bar(2, 10, rec("b.obj", 2.0))
    bar(3, 10, rec("c.obj", 10.0))
    bar(4, 10, rec("d.obj", 4.0, "failed"))
    bar(10, 10, rec("e.obj", 4.0))
    bar.close()
    assert plain.getvalue().splitlines() == [
        "[1/10] a.obj skipped", "[2/10] b.obj ok, ETA 8s",      # 2 s x 8 left / 2
        "[3/10] c.obj ok, ETA 21s",                               # median 6 s x 7 / 2
        "[4/10] d.obj failed, ETA 12s",                           # median 4 s x 6 / 2
        "[10/10] e.obj ok"]
    assert "\r" not in plain.getvalue()
    assert b.Progress().eta(1) is None
    one = b.Progress(io.StringIO())
    one.set_workers(8)
    one(1, 3, rec("a.obj", 90.0))
    assert one.eta(2) == 90.0                                # two left run side by side


def test_progress_on_a_terminal_rewrites_one_line():
    tty = Terminal()
    bar = b.Progress(tty)
    bar(1, 3, rec("longer-name.obj", 65.0))
    bar(2, 3, rec("b.obj", 65.0))
    bar.close()
    assert tty.getvalue() == ("\r[1/3] longer-name.obj ok, ETA 2m10s"
                              "\r[2/3] b.obj ok, ETA 1m05s" + " " * 10 + "\n")
    assert [b.format_seconds(s) for s in (0, 0.2, 59, 60, 3599.5, 7380)] == ["0s", "1s", "59s", "1m00s",
                                                                            "1h00m", "2h03m"]


def test_progress_forced_into_a_pipe_is_plain_lines(good, tmp_path):
    proc = subprocess.run([sys.executable, "-m", "nprcli.cli", "batch", str(good), "--out-dir", str(tmp_path / "o"),
                           "--size", SIZE, "-j", "1", "--progress"], cwd=REPO, capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stderr.splitlines()
    assert "\r" not in proc.stderr
    assert lines[0].startswith("[1/2] spot.obj ok, ETA ") and lines[1] == "[2/2] suzanne.obj ok"
    assert lines[2] == "rendered 2, skipped 0, failed 0"
