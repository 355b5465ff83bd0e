"""Reading a drawing for comparison from a path, bytes or a Drawing: SVG or JSON, told by content
(then by extension)."""

from __future__ import annotations

import os
from pathlib import Path

from nprcli.compare.lines import DrawingLines
from nprcli.errors import NprError


def sniff(data: bytes, name: str = "") -> str | None:
    """``"svg"`` or ``"json"`` from the first byte that is not white space (or the name's
    extension), None if neither."""
    head = data.lstrip()[:1]
    if head == b"<":
        return "svg"
    if head in (b"{", b"["):
        return "json"
    ext = Path(name).suffix.lower().lstrip(".")
    return ext if ext in ("svg", "json") else None


def read_bytes(source, fmt: str = "svg") -> tuple[bytes, str]:
    """(bytes, name) of a path, bytes or a Drawing (encoded as ``fmt``); NprError naming a
    missing or unreadable file."""
    if isinstance(source, (bytes, bytearray)):
        return bytes(source), "<bytes>"
    from nprcli.drawing import Drawing
    if isinstance(source, Drawing):
        return source.encode(fmt), f"<drawing as {fmt}>"
    path = Path(os.fspath(source))
    try:
        return path.read_bytes(), str(path)
    except FileNotFoundError:
        raise NprError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise NprError(f"{path}: is a folder, not a drawing") from None
    except OSError as exc:
        raise NprError(f"{path}: cannot read ({exc.strerror})") from None


def read_drawing(source, name: str | None = None, fmt: str = "svg") -> DrawingLines:
    """The lines of an npr SVG or JSON drawing: a path, bytes, or a Drawing (encoded as ``fmt``).
    Raises NprError naming the file if it is missing or not an npr drawing."""
    data, default_name = read_bytes(source, fmt)
    name = name or default_name
    kind = sniff(data, name)
    if kind == "svg":
        from nprcli.compare.svg_reader import read_svg
        return read_svg(data, name)
    if kind == "json":
        from nprcli.compare.json_reader import read_json
        return read_json(data, name)
    raise NprError(f"{name}: not an npr drawing (neither SVG nor JSON)")
