"""Standard output as an output: the path ``-`` in an :class:`~nprcli.output.atomic.OutputSet`."""

from __future__ import annotations

import hashlib
import os
import sys

from nprcli.errors import NprError
from nprcli.output.atomic import OutputSet

STDOUT = "-"   # the output path that means standard output


class PipedOutputSet(OutputSet):
    """An output set in which ``-`` is standard output. Its bytes are held in memory and written
    (binary) once the files of the set are renamed over their targets, so a failed or
    interrupted run writes nothing there either. ``stream``: a binary stream, by default
    ``sys.stdout.buffer`` at commit time."""

    def __init__(self, stream=None) -> None:
        super().__init__()
        self._stream = stream
        self._piped: bytes | None = None

    def add(self, path: str | os.PathLike, data: bytes) -> str:
        if str(path) != STDOUT:
            return super().add(path, data)
        if self._piped is not None:
            raise NprError("-: standard output is written twice")
        self._piped = bytes(data)
        return hashlib.sha256(self._piped).hexdigest()

    def commit(self) -> None:
        super().commit()
        if self._piped is None:
            return
        data, self._piped = self._piped, None
        stream = self._stream
        if stream is None:
            sys.stdout.flush()   # whatever text went first stays first
            stream = sys.stdout.buffer
        stream.write(data)
        stream.flush()

    def discard(self) -> None:
        super().discard()
        self._piped = None
