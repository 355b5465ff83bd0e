"""A model read from standard input (the model path ``-``): its bytes, in a format named by the
caller, go through the same readers as a file and errors name ``<stdin>``."""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

from nprcli.errors import NprError
from nprcli.mesh.load import SUPPORTED, RawObject, load_objects

STDIN = "-"              # the model path that means standard input
STDIN_NAME = "<stdin>"   # what messages call it
INPUT_FORMATS = tuple(ext.lstrip(".") for ext in SUPPORTED)


def display_name(path: str | os.PathLike) -> str:
    """``path`` as messages name it: ``<stdin>`` for ``-``."""
    return STDIN_NAME if str(path) == STDIN else str(path)


def load_bytes(data: bytes, fmt: str, name: str = STDIN_NAME) -> list[RawObject]:
    """The objects of a mesh file's bytes in format ``fmt`` (one of INPUT_FORMATS), read as
    :func:`load_objects` reads a file (through a temporary file, removed afterwards); an
    NprError names ``name``. A glTF's external buffers cannot be found: embed them, or use GLB."""
    fmt = fmt.lower().lstrip(".")
    if fmt not in INPUT_FORMATS:
        raise NprError(f"{name}: unknown mesh format '{fmt}' (supported: {', '.join(INPUT_FORMATS)})")
    if not data:
        raise NprError(f"{name}: empty input (no {fmt.upper()} data)")
    with tempfile.TemporaryDirectory(prefix="npr-stdin-") as folder:
        path = Path(folder) / f"stdin.{fmt}"
        path.write_bytes(data)
        try:
            return load_objects(path)
        except NprError as exc:   # the same error, naming the input instead of the temporary
            exc.args = (str(exc).replace(str(path), name),) + exc.args[1:]
            raise


def load_input(path: str | os.PathLike, fmt: str | None = None, stream=None) -> list[RawObject]:
    """The objects of a model file, or of standard input (binary ``stream``, by default
    ``sys.stdin.buffer``) when ``path`` is ``-``: then ``fmt`` names its format."""
    if str(path) != STDIN:
        return load_objects(path)
    if not fmt:
        raise NprError(f"{STDIN_NAME}: the format of a model read from standard input is not known")
    data = (stream or sys.stdin.buffer).read()
    return load_bytes(data, fmt)
