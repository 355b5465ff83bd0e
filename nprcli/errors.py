"""User-facing errors: one line, naming the file and the problem."""

EXCERPT_CHARS = 60  # input quoted in a message is cut to about this many characters


class NprError(Exception):
    """An error the CLI prints as one line (no traceback) and exits non-zero on.

    The message should already name the file, e.g. ``"bunny.obj: no faces"``.
    """

    exit_code = 2


class StyleError(NprError):
    """A style file problem, formatted ``FILE:LINE:COL: key.path: message``."""


def shorten(text: str, limit: int = 120) -> str:
    """A message from elsewhere (an exception's text) made one line of at most about ``limit``
    characters."""
    lines = str(text).strip().splitlines()
    line = " ".join(lines[0].split()) if lines else ""
    return line if len(line) <= limit else line[:limit].rstrip() + "..."


def excerpt(value, limit: int = EXCERPT_CHARS) -> str:
    """``value`` (text, bytes or anything printable) quoted for a one-line message: control
    characters escaped, and only its start kept when it is longer than ``limit`` characters,
    with the total length said (``'v 0.34 -0.33 ...' (330711 characters)``)."""
    if isinstance(value, (bytes, bytearray)):
        text = bytes(value[: 4 * limit]).decode("utf-8", "replace")
        total, unit, whole = len(value), "bytes", len(value) <= 4 * limit
    else:
        text = value if isinstance(value, str) else str(value)
        total, unit, whole = len(text), "characters", True
    if whole and len(text) <= limit:
        return repr(text)
    quoted = repr(text[:limit])
    return f"{quoted[:-1]}...{quoted[-1]} ({total} {unit})"
