"""Atomic output, one file or a set: every file is first written to a temporary file beside its
target; a set is renamed over its targets only once every member is written, so a failed or
interrupted run leaves every old file as it was (and no temporary behind)."""

from __future__ import annotations

import contextlib
import hashlib
import os
import signal
import tempfile
import threading
from pathlib import Path

from nprcli.errors import NprError


def _folder(target: Path) -> Path:
    return target.parent if str(target.parent) else Path(".")


def check_destination(path: str | os.PathLike) -> None:
    """Fail now, before any work, if ``path`` cannot be written: its folder must exist and be
    writable, and the path itself must not be a folder."""
    target = Path(path)
    folder = _folder(target)
    if not folder.is_dir():
        raise NprError(f"{target}: output folder '{folder}' does not exist")
    if target.is_dir():
        raise NprError(f"{target}: is a folder, not an output file")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise NprError(f"{target}: output folder '{folder}' is not writable")


def _key(path: Path) -> str:
    return os.path.normcase(os.path.abspath(path))


class OutputSet:
    """Files staged as temporaries beside their targets and renamed over them together by
    :meth:`commit`. Leaving the ``with`` block without committing (an error, Ctrl-C) removes
    the temporaries and leaves the targets untouched."""

    def __init__(self) -> None:
        self._staged: list[tuple[Path, str, str]] = []     # (target, temporary, sha256 of the bytes)

    def add(self, path: str | os.PathLike, data: bytes) -> str:
        """Stage ``data`` for ``path``; returns the sha256 (hex) of ``data``."""
        target = Path(path)
        if any(_key(t) == _key(target) for t, _, _ in self._staged):
            raise NprError(f"{target}: the same output is written twice")
        check_destination(target)
        digest = hashlib.sha256(data).hexdigest()
        # Ctrl-C waits while a temporary exists that is not yet on the list discard() clears
        with _interrupt_deferred():
            try:
                fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=_folder(target))
            except OSError as exc:
                raise NprError(f"{target}: cannot write output ({exc.strerror})") from None
            try:
                with os.fdopen(fd, "wb") as fh:
                    fh.write(data)
                os.chmod(tmp, 0o644)
            except BaseException as exc:
                _unlink(tmp)
                if isinstance(exc, OSError):
                    raise NprError(f"{target}: cannot write output ({exc.strerror})") from None
                raise
            self._staged.append((target, tmp, digest))
        return digest

    def digests(self) -> dict[str, str]:
        """{target path: sha256 of its staged bytes}, in the order staged."""
        return {str(t): d for t, _, d in self._staged}

    def commit(self) -> None:
        """Rename every staged file over its target (Ctrl-C waits until all are renamed)."""
        with _interrupt_deferred():
            try:
                while self._staged:
                    target, tmp, _ = self._staged[0]
                    os.replace(tmp, target)
                    self._staged.pop(0)
            except OSError as exc:
                self.discard()
                raise NprError(f"{target}: cannot write output ({exc.strerror})") from None

    def discard(self) -> None:
        """Remove every staged temporary; the targets stay as they were."""
        while self._staged:
            _unlink(self._staged.pop()[1])

    def __enter__(self) -> OutputSet:
        return self

    def __exit__(self, *exc) -> None:
        self.discard()


def write_set(items) -> None:
    """Write every ``(path, bytes)`` of ``items`` as one set: all are replaced, or none."""
    with OutputSet() as out:
        for path, data in items:
            out.add(path, data)
        out.commit()


def write_atomic(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` so that a failure never leaves a partial or clobbered file."""
    write_set([(path, data)])


def _unlink(path: str) -> None:
    try:
        os.unlink(path)
    except OSError:
        pass


@contextlib.contextmanager
def _interrupt_deferred():
    """Hold a SIGINT that arrives inside the block until the block ends (main thread only:
    elsewhere Python cannot install handlers, and SIGINT lands in the main thread anyway)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    old = signal.signal(signal.SIGINT, lambda signum, frame: caught.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)
        if caught:
            if callable(old):
                old(signal.SIGINT, None)
            elif old == signal.SIG_DFL:
                raise KeyboardInterrupt
