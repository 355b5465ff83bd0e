"""``npr batch --scheduler local[:N]``: a local Dask cluster started for the run, drawings byte for
byte those of a serial run; workers' npr versions checked before any work."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from nprcli import __version__, cluster
from nprcli.errors import NprError
from tests.support import MODELS, REPO, npr

distributed = pytest.importorskip("distributed")  # a test dependency (pyproject [test] extra)

SIZE = "160x160"


def run_batch(*args, timeout=300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "nprcli.cli", "batch", *map(str, args)], cwd=REPO,
                          capture_output=True, text=True, timeout=timeout)


def test_local_cluster_matches_a_serial_run_byte_for_byte(tmp_path):
    models = tmp_path / "models"
    models.mkdir()
    for name in ("suzanne.obj", "spot.obj", "fandisk.obj"):
        shutil.copy(MODELS / name, models / name)
    common = ("--size", SIZE, "--style", "sketchy", "--seed", "3", "--format", "svg,json")
    serial, local = tmp_path / "serial", tmp_path / "local"
    r1 = run_batch(models, "--out-dir", serial, "-j", "1", *common)
    r2 = run_batch(models, "--out-dir", local, "--scheduler", "local:2", "--manifest", tmp_path / "m.jsonl",
                   "--progress", *common)
    assert r1.returncode == 0 and r2.returncode == 0, r1.stderr + r2.stderr
    names = sorted(p.name for p in serial.iterdir())
    assert len(names) == 12 and names == sorted(p.name for p in local.iterdir())   # drawings and their records
    for n in names:
        assert (serial / n).read_bytes() == (local / n).read_bytes(), n
    recs = [json.loads(ln) for ln in (tmp_path / "m.jsonl").read_text().splitlines()]
    assert [Path(r["input"]).name for r in recs] == ["fandisk.obj", "spot.obj", "suzanne.obj"]
    assert all(r["status"] == "ok" for r in recs)
    assert "[3/3]" in r2.stderr and "rendered 3, skipped 0, failed 0" in r2.stderr
    assert "Traceback" not in r2.stderr and "distributed." not in r2.stderr     # no Dask logging


def test_local_scheduler_spelling():
    assert cluster.local_workers("local", 6) == 6
    assert cluster.local_workers("local:3", 6) == 3
    assert cluster.local_workers("tcp://10.0.0.5:8786", 6) is None
    assert cluster.local_workers("localhost:8786", 6) is None
    for bad in ("local:0", "local:x", "local:", "local:-1"):
        with pytest.raises(NprError, match="local:N"):
            cluster.local_workers(bad, 2)


def test_a_bad_local_spelling_is_a_usage_error(tmp_path):
    res = npr("batch", MODELS / "suzanne.obj", "--out-dir", tmp_path / "out", "--scheduler", "local:zero")
    assert res.exit_code == 2 and "local:N" in res.stderr and len(res.stderr.strip().splitlines()) == 1


def test_worker_versions_compared():
    cluster.check_worker_versions({"tcp://10.0.0.7:40000": __version__, "tcp://10.0.0.8:40000": __version__},
                                  __version__)
    cluster.check_worker_versions({}, __version__)
    with pytest.raises(NprError) as err:
        cluster.check_worker_versions({"tcp://10.0.0.7:40000": __version__, "tcp://10.0.0.8:40001": "0.0.9"},
                                      __version__)
    msg = str(err.value)
    assert "tcp://10.0.0.8:40001" in msg and "0.0.9" in msg and __version__ in msg and "\n" not in msg
    with pytest.raises(NprError, match=r"worker tcp://10.0.0.9:1: cannot run npr \(ModuleNotFoundError"):
        cluster.check_worker_versions({"tcp://10.0.0.9:1": ModuleNotFoundError("No module named 'nprcli'")},
                                      __version__)


def test_versions_read_from_real_workers():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as lc, \
            distributed.Client(lc, set_as_default=False) as client:
        client.wait_for_workers(2)
        cluster.check_versions(client)                       # the same npr: passes
        versions = client.run(cluster.npr_version, on_error="return")
        assert sorted(versions) == sorted(lc.scheduler_info["workers"]) and len(versions) == 2
        with pytest.raises(NprError, match="has npr " + __version__.replace(".", r"\.") + ", this process npr 9.9"):
            cluster.check_worker_versions(versions, "9.9")


def test_local_without_dask_names_the_extra(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "dask.distributed", None)      # import fails like a missing extra
    res = npr("batch", MODELS / "suzanne.obj", "--out-dir", tmp_path / "out", "--scheduler", "local:2")
    assert res.exit_code == 2
    assert res.stderr.strip() == "npr: error: a Dask scheduler needs 'pip install npr[dask]'"
