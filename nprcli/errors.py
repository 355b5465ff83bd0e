"""User-facing errors: one line, naming the file and the problem."""


class NprError(Exception):
    """An error the CLI prints as one line (no traceback) and exits non-zero on.

    The message should already name the file, e.g. ``"bunny.obj: no faces"``.
    """

    exit_code = 2


class StyleError(NprError):
    """A style file problem, formatted ``FILE:LINE:COL: key.path: message``."""
