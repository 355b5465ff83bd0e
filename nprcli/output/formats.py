"""Which output format a path asks for."""

from __future__ import annotations

from pathlib import Path

from nprcli.errors import NprError

FORMATS = ("svg", "png", "json")


def format_of(path: str, fmt: str | None, formats=FORMATS) -> str:
    """Output format: ``fmt`` if given, else the file's extension (one of ``formats``). A
    format that contradicts a known extension (``x.png`` as SVG) is an error."""
    ext = Path(path).suffix.lower().lstrip(".")
    if fmt:
        if ext in formats and ext != fmt:
            raise NprError(f"{path}: format {fmt} contradicts the extension '.{ext}'")
        return fmt
    if ext not in formats:
        names = ", ".join("." + f for f in formats)
        raise NprError(f"{path}: cannot tell the output format from '.{ext}' (use {names} or --format)")
    return ext
