"""Golden-file tests of drawings, for pytest (or any test runner: failures are AssertionErrors).

    from nprcli.testing import assert_drawings_match

    def test_spot():
        drawing = nprcli.render("spot.obj", style="technical", size=(400, 400))
        assert_drawings_match(drawing, "tests/golden/spot-technical.svg", tolerance=0.05)

A missing golden, or any golden while ``NPR_UPDATE_GOLDENS=1`` is set, is written from the actual
drawing instead, and the test passes with a :class:`GoldenWritten` warning. On a mismatch the
overlay PNG (lines only in the actual drawing red, only in the golden blue, shared grey) goes
beside the actual file (``out.svg`` -> ``out.diff.png``); an actual drawing given as bytes or a
Drawing is written with its overlay to ``$NPR_DIFF_DIR``, by default ``npr-diffs/`` in the
system's temporary folder (``GOLDEN.actual.svg``, ``GOLDEN.diff.png``).
"""

from __future__ import annotations

import os
import tempfile
import warnings
from pathlib import Path

from nprcli.compare import DEFAULT_TOLERANCE

UPDATE_ENV = "NPR_UPDATE_GOLDENS"
DIFF_DIR_ENV = "NPR_DIFF_DIR"


class GoldenWritten(UserWarning):
    """A golden file was written (or found unchanged) instead of compared."""


def _golden_format(golden: Path) -> str:
    fmt = golden.suffix.lower().lstrip(".")
    if fmt not in ("svg", "json"):
        raise ValueError(f"{golden}: a golden drawing is .svg or .json")
    return fmt


def _actual_bytes(actual, fmt: str) -> tuple[bytes, Path | None]:
    """The actual drawing's bytes in the golden's format, and its path if it is a file."""
    from nprcli.compare.read import read_bytes, sniff

    data, _ = read_bytes(actual, fmt)
    if sniff(data) not in (fmt, None):
        raise ValueError(f"the actual drawing is {sniff(data)}, the golden {fmt}")
    is_file = isinstance(actual, (str, os.PathLike))
    return data, Path(actual) if is_file else None


def diff_dir() -> Path:
    """Where overlays of drawings that are not files go: $NPR_DIFF_DIR or <tmp>/npr-diffs."""
    return Path(os.environ.get(DIFF_DIR_ENV) or Path(tempfile.gettempdir()) / "npr-diffs")


def _write_golden(golden: Path, data: bytes, reason: str) -> None:
    from nprcli.output.atomic import write_atomic

    golden.parent.mkdir(parents=True, exist_ok=True)
    if golden.exists() and golden.read_bytes() == data:
        warnings.warn(GoldenWritten(f"{golden}: golden unchanged ({reason})"), stacklevel=3)
        return
    write_atomic(golden, data)
    warnings.warn(GoldenWritten(f"{golden}: golden written ({reason}); check it and commit it"), stacklevel=3)


def assert_drawings_match(actual, golden, tolerance: float = DEFAULT_TOLERANCE, *, check_style: bool = False):
    """Assert that ``actual`` (a path, SVG or JSON bytes, or a Drawing) draws the same lines as
    the ``golden`` file (.svg or .json) within ``tolerance`` px (see ``npr diff``).

    Returns the :class:`~nprcli.compare.diff.Comparison` (None when the golden was written).
    Raises AssertionError with the figures and the overlay's path when they differ.
    """
    from nprcli.compare import compare, overlay_png, read_drawing, report
    from nprcli.output.atomic import write_atomic

    golden = Path(golden)
    fmt = _golden_format(golden)
    data, actual_path = _actual_bytes(actual, fmt)
    if os.environ.get(UPDATE_ENV) == "1":
        _write_golden(golden, data, f"{UPDATE_ENV}=1")
        return None
    if not golden.exists():
        _write_golden(golden, data, "there was none")
        return None
    name = str(actual_path) if actual_path else f"actual {golden.name}"
    result = compare(read_drawing(data, name), read_drawing(golden), tolerance, check_style=check_style)
    if result.match:
        return result
    if actual_path is not None:
        overlay = actual_path.with_name(actual_path.stem + ".diff.png")
    else:
        folder = diff_dir()
        folder.mkdir(parents=True, exist_ok=True)
        overlay = folder / f"{golden.stem}.diff.png"
        write_atomic(folder / f"{golden.stem}.actual.{fmt}", data)
    write_atomic(overlay, overlay_png(result))
    raise AssertionError(f"{name} does not match {golden} at {tolerance:g} px\n{report(result)}\n"
                         f"overlay (red: only in the actual drawing, blue: only in the golden): {overlay}\n"
                         f"if the change is intended: {UPDATE_ENV}=1 writes the golden")
