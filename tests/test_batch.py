"""``npr batch``: inputs, output names and collisions, failures, manifest, skip, shards, jobs, Dask."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from nprcli import batch as b
from nprcli.cli.batch import batch, parse_shard
from nprcli.errors import NprError
from tests.support import MODELS, REPO, npr, npr_command

SIZE = "160x160"


def batch_cmd() -> list[str]:
    """``npr batch`` through ``python -m nprcli.cli`` (no installed script needed): for the
    tests that need processes of their own (worker pools, stderr not a terminal, Dask)."""
    return [sys.executable, "-m", "nprcli.cli", "batch"]


def run_batch(*args, timeout=300) -> subprocess.CompletedProcess:
    return subprocess.run(batch_cmd() + [str(a) for a in args], cwd=REPO, capture_output=True,
                          text=True, timeout=timeout)


def invoke(*args):
    """Run the click command in-process; returns click's Result (exit_code, stdout, stderr).
    (``npr("batch", ...)`` runs it through the ``npr`` group instead.)"""
    return CliRunner().invoke(batch, [str(a) for a in args], catch_exceptions=False)


@pytest.fixture
def models(tmp_path) -> Path:
    """models/ with suzanne and spot, sub/ with a second suzanne copy, a corrupt OBJ, a stray .txt."""
    d = tmp_path / "models"
    (d / "sub").mkdir(parents=True)
    shutil.copy(MODELS / "suzanne.obj", d / "suzanne.obj")
    shutil.copy(MODELS / "spot.obj", d / "spot.obj")
    shutil.copy(MODELS / "suzanne.obj", d / "sub" / "monkey.obj")
    (d / "broken.obj").write_text("v 1 2 oops\nf 1 2 x\n\x00\x01 garbage\n")
    (d / "notes.txt").write_text("not a mesh\n")
    return d


def manifest_of(path: Path) -> list[dict]:
    lines = path.read_text().splitlines()
    return [json.loads(ln) for ln in lines]


def drawings(folder: Path) -> list[str]:
    """The file names in ``folder`` but the hidden ones (each output's record of what made it)."""
    return sorted(p.name for p in folder.iterdir() if not p.name.startswith("."))


# ------------------------------------------------------------- unit level ---

def test_expand_inputs_files_folders_globs_sorted_dedup(models):
    found = b.expand_inputs([str(models), str(models / "**" / "*.obj"), str(models / "spot.obj"),
                             str(models / "sub" / ".." / "spot.obj")])
    names = [Path(p).relative_to(models).as_posix() for p in found]
    assert names == ["broken.obj", "spot.obj", "sub/monkey.obj", "suzanne.obj"]
    with pytest.raises(NprError, match="no such file"):
        b.expand_inputs([str(models / "missing.obj")])
    with pytest.raises(NprError, match="matches no files"):
        b.expand_inputs([str(models / "*.stl")])


def test_parse_shard():
    assert parse_shard("1/1") == (1, 1) and parse_shard("3/8") == (3, 8)
    for bad in ("0/2", "3/2", "1/0", "x/2", "2", "1/2/3", "-1/2"):
        with pytest.raises(NprError, match="--shard"):
            parse_shard(bad)


def test_name_template_fields(tmp_path):
    jobs = b.plan([str(tmp_path / "a" / "bunny.obj")], str(tmp_path / "out"),
                  "{parent}_{stem}_{style}_{frame}_{index:03d}", "ink", ["svg", "png"])
    assert [Path(p).name for p, _ in jobs[0].outputs] == ["a_bunny_ink_0_000.svg", "a_bunny_ink_0_000.png"]
    with pytest.raises(NprError, match="unknown field"):
        b.plan(["x.obj"], "out", "{stem}-{nope}", "ink", ["svg"])
    with pytest.raises(NprError, match="leaves the output folder"):
        b.plan(["x.obj"], "out", "../{stem}", "ink", ["svg"])


def test_default_jobs_is_usable_cores():
    assert b.default_jobs() == len(os.sched_getaffinity(0))


# ------------------------------------------------------------ end to end ---

def test_corrupt_model_does_not_stop_the_batch(models, tmp_path):
    out, man = tmp_path / "out", tmp_path / "run.jsonl"
    res = npr("batch", models, "--style", "ink", "--out-dir", out, "--size", SIZE, "--name",
               "{parent}-{stem}-{style}", "--format", "svg,json", "--manifest", man, "--jobs", "1")
    assert res.exit_code == 3, res.stderr
    assert "Traceback" not in res.stderr
    expected = {f"{parent}-{stem}-ink.{ext}" for parent, stem in
                [("models", "spot"), ("models", "suzanne"), ("sub", "monkey")] for ext in ("svg", "json")}
    assert set(drawings(out)) == expected          # nothing partial, nothing for broken.obj
    for p in out.glob("*.svg"):
        assert p.read_text().lstrip().startswith(("<?xml", "<svg"))
    recs = manifest_of(man)
    assert [Path(r["input"]).name for r in recs] == ["broken.obj", "spot.obj", "monkey.obj", "suzanne.obj"]
    by = {Path(r["input"]).name: r for r in recs}
    for r in recs:
        assert set(r) == {"input", "status", "outputs", "counts", "seconds", "error"}
        assert isinstance(r["seconds"], float) and r["seconds"] >= 0
    assert by["broken.obj"]["status"] == "failed" and by["broken.obj"]["outputs"] == []
    assert "broken.obj" in by["broken.obj"]["error"] and "\n" not in by["broken.obj"]["error"]
    for name in ("spot.obj", "monkey.obj", "suzanne.obj"):
        r = by[name]
        assert r["status"] == "ok" and r["error"] is None
        assert r["counts"]["faces"] > 0 and r["counts"]["marks"] > 0
        assert all(Path(p).exists() for p in r["outputs"]) and len(r["outputs"]) == 2
    err = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert "rendered 3, skipped 0, failed 1" in err
    assert any("failed:" in ln and "broken.obj" in ln for ln in err)
    assert not any(p.name.endswith(".tmp") for p in out.iterdir())


def test_skip_existing_second_run_renders_nothing(good, tmp_path):
    out, man = tmp_path / "out", tmp_path / "m.jsonl"
    first = invoke(good, "--out-dir", out, "--size", SIZE, "-j", "1")
    assert first.exit_code == 0, first.stderr
    assert "rendered 2, skipped 0, failed 0" in first.stderr
    mtimes = {p.name: p.stat().st_mtime_ns for p in out.iterdir()}
    second = invoke(good, "--out-dir", out, "--size", SIZE, "-j", "1", "--skip-existing", "--manifest", man)
    assert second.exit_code == 0, second.stderr
    assert "rendered 0, skipped 2, failed 0" in second.stderr
    assert {p.name: p.stat().st_mtime_ns for p in out.iterdir()} == mtimes
    recs = manifest_of(man)
    assert [r["status"] for r in recs] == ["skipped", "skipped"]
    assert all(r["outputs"] and r["error"] is None for r in recs)
    # a new format means the outputs are not all there: rendered again
    third = invoke(good, "--out-dir", out, "--size", SIZE, "-j", "1", "--skip-existing", "--format", "svg,png")
    assert third.exit_code == 0 and "rendered 2, skipped 0" in third.stderr
    assert len(list(out.glob("*.png"))) == 2


def test_shards_cover_inputs_exactly_once(models, tmp_path):
    seen = []
    for i in (1, 2):
        man = tmp_path / f"shard{i}.jsonl"
        res = invoke(models, "--out-dir", tmp_path / "out", "--size", SIZE, "-j", "1", "--name", "{index}-{stem}",
                     "--shard", f"{i}/2", "--manifest", man)
        assert res.exit_code in (0, 3), res.stderr
        seen.append([r["input"] for r in manifest_of(man)])
    everything = b.expand_inputs([str(models)])
    assert sorted(seen[0] + seen[1]) == sorted(everything)
    assert not set(seen[0]) & set(seen[1])
    assert seen[0] == everything[0::2] and seen[1] == everything[1::2]
    # more shards than inputs: an empty shard is fine (Slurm arrays)
    res = invoke(models, "--out-dir", tmp_path / "out", "--shard", "9/9", "-j", "1")
    assert res.exit_code == 0 and "rendered 0, skipped 0, failed 0" in res.stderr
    bad = invoke(models, "--out-dir", tmp_path / "out", "--shard", "3/2")
    assert bad.exit_code == 2 and "--shard" in bad.stderr


def test_name_collision_detected_before_any_work(models, tmp_path):
    shutil.copy(models / "spot.obj", models / "sub" / "spot.obj")
    out, man = tmp_path / "out", tmp_path / "m.jsonl"
    # a template given explicitly is taken as written (the default one keeps names apart itself)
    res = npr("batch", models, "--out-dir", out, "--manifest", man, "--size", SIZE, "--name", "{stem}-{style}")
    assert res.exit_code == 2
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("npr: error: output name collision"), res.stderr
    assert str(Path("models") / "spot.obj") in lines[0] and str(Path("sub") / "spot.obj") in lines[0]
    assert not out.exists() and not man.exists()
    # collisions are checked over all inputs, even ones outside this shard
    res = invoke(models, "--out-dir", out, "--shard", "1/4", "--name", "{stem}")
    assert res.exit_code == 2 and "collision" in res.stderr and not out.exists()
    # ... and {parent} resolves it
    ok = invoke(models / "spot.obj", models / "sub" / "spot.obj", "--out-dir", out, "--size", SIZE, "-j", "1",
                "--name", "{parent}/{stem}")
    assert ok.exit_code == 0, ok.stderr
    assert (out / "models" / "spot.svg").exists() and (out / "sub" / "spot.svg").exists()


def test_jobs_2_matches_jobs_1(good, tmp_path):
    one, two = tmp_path / "one", tmp_path / "two"
    r1 = run_batch(good, "--out-dir", one, "--size", SIZE, "--jobs", "1", "--style", "sketchy", "--seed", "7")
    r2 = run_batch(good, "--out-dir", two, "--size", SIZE, "--jobs", "2", "--style", "sketchy", "--seed", "7",
                   "--manifest", tmp_path / "m.jsonl", "--progress")
    assert r1.returncode == 0 and r2.returncode == 0, r1.stderr + r2.stderr
    names = drawings(one)
    assert names == ["spot-sketchy.svg", "suzanne-sketchy.svg"]
    assert names == drawings(two)
    for n in names:
        assert (one / n).read_bytes() == (two / n).read_bytes()
    assert "[1/2]" in r2.stderr and "[2/2]" in r2.stderr        # --progress forces the bar
    assert "[1/2]" not in r1.stderr                              # stderr not a TTY: no bar
    assert [r["status"] for r in manifest_of(tmp_path / "m.jsonl")] == ["ok", "ok"]


def test_jobs_pool_with_failure(models, tmp_path):
    res = invoke(models, "--out-dir", tmp_path / "out", "--size", SIZE, "--jobs", "2", "--name", "{index}")
    assert res.exit_code == 3
    assert "rendered 3, skipped 0, failed 1" in res.stderr
    assert drawings(tmp_path / "out") == ["1.svg", "2.svg", "3.svg"]


def crash_on_spot(input_path, *args):
    """Worker stand-in (top level, importable by spawned workers): spot.obj kills its process."""
    if Path(input_path).name == "spot.obj":
        os._exit(9)
    return b.render_one(input_path, *args)


def test_crashing_worker_fails_only_its_model(models, tmp_path):
    from nprcli.style.schema import Style

    jobs = b.plan(b.expand_inputs([str(models)]), str(tmp_path / "out"), "{index}", "default", ["svg"])
    (tmp_path / "out").mkdir()
    opt = b.BatchOptions(style=Style(), size=(96, 96), jobs=2)
    recs = b.run_batch(jobs, opt, fn=crash_on_spot)
    status = {Path(r["input"]).name: r["status"] for r in recs}
    assert status == {"broken.obj": "failed", "spot.obj": "failed", "monkey.obj": "ok", "suzanne.obj": "ok"}
    spot = next(r for r in recs if r["input"].endswith("spot.obj"))
    assert "worker died" in spot["error"] and "spot.obj" in spot["error"]


def test_usage_errors_are_one_line(models, tmp_path):
    for args, word in [((tmp_path / "nope.obj",), "nope.obj"),
                       ((models, "--style", "no-such-style"), "no-such-style"),
                       ((models, "--format", "svg,pdf"), "pdf"),
                       ((models, "--name", "{stem}-{colour}"), "colour")]:
        res = invoke(*args, "--out-dir", tmp_path / "out")
        assert res.exit_code == 2, (args, res.stderr)
        lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
        assert len(lines) == 1 and lines[0].startswith("npr: error:") and word in lines[0], res.stderr
    assert not (tmp_path / "out").exists()


def test_scheduler_without_dask(monkeypatch, good, tmp_path):
    monkeypatch.setitem(sys.modules, "dask.distributed", None)      # import fails like a missing extra
    res = invoke(good, "--out-dir", tmp_path / "out", "--scheduler", "tcp://127.0.0.1:1")
    assert res.exit_code == 2
    assert "a Dask scheduler needs 'pip install npr[dask]'" in res.stderr


def test_dask_local_cluster(models, tmp_path):
    import distributed  # a test dependency (pyproject [test] extra)
    out, man = tmp_path / "out", tmp_path / "m.jsonl"
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, protocol="tcp",
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        proc = run_batch(models, "--out-dir", out, "--size", SIZE, "--name", "{parent}-{stem}", "--manifest", man,
                         "--scheduler", cluster.scheduler_address)
    assert proc.returncode == 3, proc.stderr
    assert "rendered 3, skipped 0, failed 1" in proc.stderr
    assert drawings(out) == ["models-spot.svg", "models-suzanne.svg", "sub-monkey.svg"]
    recs = manifest_of(man)
    assert [r["status"] for r in recs] == ["failed", "ok", "ok", "ok"]
    assert recs[1]["counts"]["faces"] > 0


def test_registered_npr_batch(good, tmp_path):
    proc = subprocess.run(npr_command() + ["batch", str(good), "--out-dir", str(tmp_path / "o"), "--size", SIZE,
                                           "-j", "1"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert len(list((tmp_path / "o").glob("*.svg"))) == 2
