"""The command line turns transparent huge pages off (numpy's advice and the process's THP),
unless the user chose otherwise."""

import os
import subprocess
import sys

import pytest
from numpy._core import multiarray

from nprcli import page_policy
from nprcli.page_policy import ENV, KEEP_ENV, prefer_small_pages

LINUX = sys.platform.startswith("linux")


@pytest.fixture(autouse=True)
def _keep_this_process(monkeypatch):
    """In-process calls leave pytest's own THP switch alone (children would inherit it) and
    numpy's advice as it was."""
    monkeypatch.setattr(page_policy, "_disable_thp", lambda: False)
    monkeypatch.delenv(KEEP_ENV, raising=False)
    before = multiarray._get_madvise_hugepage()
    yield
    multiarray._set_madvise_hugepage(before)


def test_numpy_advice_off_when_unset(monkeypatch):
    monkeypatch.delenv(ENV, raising=False)
    prefer_small_pages()
    assert os.environ[ENV] == "0"
    assert multiarray._get_madvise_hugepage() is False


def test_user_choice_kept(monkeypatch):
    monkeypatch.setenv(ENV, "1")
    multiarray._set_madvise_hugepage(True)
    prefer_small_pages()
    assert os.environ[ENV] == "1"
    assert multiarray._get_madvise_hugepage() is True


PROBE = ("import os, subprocess, sys\nfrom nprcli.page_policy import thp_disabled\nbefore = thp_disabled()\n"
         "from nprcli.cli import main\n"
         "try:\n    main(['info', 'missing.obj'], standalone_mode=False)\nexcept BaseException:\n    pass\n"
         "from numpy._core import multiarray\n"
         "child = subprocess.run([sys.executable, '-c', 'from nprcli.page_policy import thp_disabled; "
         "print(thp_disabled())'], capture_output=True, text=True).stdout.strip()\n"
         "print(before, os.environ.get('NUMPY_MADVISE_HUGEPAGE'), multiarray._get_madvise_hugepage(), thp_disabled(),"
         " child)\n")


def _probe(tmp_path, **extra):
    env = {k: v for k, v in os.environ.items() if k not in (ENV, KEEP_ENV)}
    env.update(extra)
    out = subprocess.run([sys.executable, "-c", PROBE], env=env, cwd=tmp_path, capture_output=True, text=True)
    return out.stdout.split()[-5:], out.stdout + out.stderr


@pytest.mark.skipif(not LINUX, reason="prctl(PR_SET_THP_DISABLE) is Linux's")
def test_cli_process_and_its_children(tmp_path):
    """The group callback runs before any subcommand; numpy imported after it reads the
    variable, and a child process inherits the THP switch: checked through the click entry."""
    got, text = _probe(tmp_path)
    assert got[1:] == ["0", "False", "True", "True"], text


@pytest.mark.skipif(not LINUX, reason="prctl(PR_SET_THP_DISABLE) is Linux's")
def test_npr_huge_pages_keeps_the_system_default(tmp_path):
    got, text = _probe(tmp_path, NPR_HUGE_PAGES="1")
    assert got[1] == "None" and got[3] == got[0], text   # numpy's variable unset, THP as it was
