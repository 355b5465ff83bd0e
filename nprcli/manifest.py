"""The batch manifest (``--manifest FILE.jsonl``): one JSON object per line, one line per input.

Lines are written as the inputs finish, so a run that is killed keeps the line of every input it
finished: a local file gets each line appended, flushed and fsync'ed; a URL (object stores cannot
append) is rewritten whole at most every UPLOAD_SECONDS. When the batch ends the file is replaced,
atomically, by the same lines in input order, so a finished run's manifest does not depend on
which worker finished first.
"""

from __future__ import annotations

import json
import os
import time

from nprcli import storage
from nprcli.errors import NprError
from nprcli.output.atomic import check_destination, write_atomic

KEYS = ("input", "status", "outputs", "counts", "seconds", "error")
UPLOAD_SECONDS = 10.0


def line(rec: dict) -> str:
    return json.dumps(rec, sort_keys=False) + "\n"


def prepare(path: str) -> None:
    """Before any work: a URL's backend must be installed; a local manifest's folder is created
    (as the output folder is) and the file must be writable."""
    if storage.is_url(path):
        storage.filesystem(path)
        return
    folder = os.path.dirname(os.path.abspath(path))
    try:
        os.makedirs(folder, exist_ok=True)
    except OSError as exc:
        raise NprError(f"{path}: cannot create the manifest folder ({exc.strerror})") from None
    check_destination(path)


class Manifest:
    """``start`` when work starts (a local file is emptied then; an error before leaves an old
    manifest as it was); ``append`` each record as its input finishes; ``finish`` with every
    record, in input order, at the end; ``abandon`` when the run stops early (what was appended
    stays)."""

    def __init__(self, path: str) -> None:
        self.path = path
        self._remote = storage.is_url(path)
        self._lines: list[str] = []
        self._sent = time.monotonic()
        self._fh = None
        self._started = False

    def start(self) -> None:
        if self._started:
            return
        self._started = True
        if not self._remote:
            try:
                self._fh = open(self.path, "w", encoding="utf-8")
            except OSError as exc:
                raise NprError(f"{self.path}: cannot write the manifest ({exc.strerror})") from None

    def append(self, rec: dict) -> None:
        self.start()
        text = line(rec)
        if self._fh is not None:
            try:
                self._fh.write(text)
                self._fh.flush()
                os.fsync(self._fh.fileno())
            except OSError as exc:
                raise NprError(f"{self.path}: cannot write the manifest ({exc.strerror})") from None
            return
        self._lines.append(text)
        if time.monotonic() - self._sent >= UPLOAD_SECONDS:
            try:
                self._upload("".join(self._lines))
            except NprError:
                pass  # tried again at the next line and at the end, where a failure is reported

    def _upload(self, text: str) -> None:
        storage.put_bytes(self.path, text.encode())
        self._sent = time.monotonic()

    def finish(self, records: list[dict]) -> None:
        self._close()
        text = "".join(line(r) for r in records)
        if self._remote:
            self._upload(text)
        else:
            write_atomic(self.path, text.encode())

    def abandon(self) -> None:
        self._close()
        if self._remote and self._lines:
            try:
                self._upload("".join(self._lines))
            except NprError:
                pass

    def _close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None
