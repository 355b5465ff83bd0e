"""The command line turns numpy's huge-page advice off, unless the user set it."""

import os
import subprocess
import sys

from numpy._core import multiarray

from nprcli.page_policy import ENV, prefer_small_pages


def test_off_when_unset(monkeypatch):
    before = multiarray._get_madvise_hugepage()
    monkeypatch.delenv(ENV, raising=False)
    try:
        prefer_small_pages()
        assert os.environ[ENV] == "0"
        assert multiarray._get_madvise_hugepage() is False
    finally:
        multiarray._set_madvise_hugepage(before)


def test_user_choice_kept(monkeypatch):
    before = multiarray._get_madvise_hugepage()
    monkeypatch.setenv(ENV, "1")
    multiarray._set_madvise_hugepage(True)
    try:
        prefer_small_pages()
        assert os.environ[ENV] == "1"
        assert multiarray._get_madvise_hugepage() is True
    finally:
        multiarray._set_madvise_hugepage(before)


def test_cli_process_and_its_children(tmp_path):
    """The group callback runs before any subcommand, and numpy imported after it reads the
    variable: checked in a real process through the click entry point."""
    env = {k: v for k, v in os.environ.items() if k != ENV}
    # --version exits before the callback; 'info' on a missing file runs it and fails cleanly
    code = ("import os\nfrom nprcli.cli import main\n"
            "try:\n    main(['info', 'missing.obj'], standalone_mode=False)\nexcept BaseException:\n    pass\n"
            "import numpy\nfrom numpy._core import multiarray\n"
            "print(os.environ.get('NUMPY_MADVISE_HUGEPAGE'), multiarray._get_madvise_hugepage())\n")
    out = subprocess.run([sys.executable, "-c", code], env=env, cwd=tmp_path, capture_output=True, text=True)
    assert out.stdout.split()[-2:] == ["0", "False"], out.stdout + out.stderr
