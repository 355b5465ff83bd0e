"""Click pieces shared by the commands: option parsers and one-line error handling."""

from __future__ import annotations

import contextlib
import os
import sys
import warnings
from pathlib import Path

import click

from nprcli.errors import NprError
from nprcli.output.formats import FORMATS, format_of  # noqa: F401  (the commands name formats by path)
from nprcli.output.piped import STDOUT


def floats(n: int):
    """Callback parsing ``n`` comma-separated finite numbers."""
    def convert(ctx, param, value):
        if value is None:
            return None
        try:
            parts = tuple(float(v) for v in value.split(","))
        except ValueError:
            raise click.BadParameter(f"expected {n} comma-separated numbers, got '{value}'") from None
        if len(parts) != n or not all(abs(p) < float("inf") for p in parts):
            raise click.BadParameter(f"expected {n} comma-separated numbers, got '{value}'")
        return parts
    return convert


def size(ctx, param, value):
    """Callback parsing WxH pixels."""
    if value is None:
        return None
    try:
        w, h = (int(v) for v in value.lower().split("x"))
    except ValueError:
        raise click.BadParameter(f"expected WxH in pixels, e.g. 1024x768, got '{value}'") from None
    if not (1 <= w <= 32768 and 1 <= h <= 32768):
        raise click.BadParameter(f"size must be between 1 and 32768 pixels, got '{value}'")
    return (w, h)


def paper(ctx, param, value):
    """Callback checking a paper name or WxHmm (nprcli.page)."""
    if value is None:
        return None
    from nprcli.page import paper_mm
    try:
        paper_mm(value)
    except ValueError as exc:
        raise click.BadParameter(str(exc)) from None
    return value


def lines(ctx, param, value):
    """Callback parsing a comma list of line types."""
    if value is None:
        return None
    from nprcli.lines.features import LINE_TYPES
    types = [t.strip() for t in value.split(",") if t.strip()]
    for t in types:
        if t not in LINE_TYPES:
            raise click.BadParameter(f"unknown line type '{t}' (known: {', '.join(LINE_TYPES)})")
    return types


EXIT_INTERRUPTED = 130   # 128 + SIGINT, what shells report for a job stopped by Ctrl-C


def run_reporting_errors(invoke):
    """Run ``invoke()``; an NprError becomes one ``npr: error:`` line and its exit code, Ctrl-C
    one ``npr: interrupted`` line (exit 130), any other exception one ``npr: internal error:``
    line (exit 70) unless NPR_DEBUG is set."""
    try:
        return invoke()
    except NprError as exc:
        click.echo(f"npr: error: {exc}", err=True)
        sys.exit(exc.exit_code)
    except KeyboardInterrupt:
        click.echo("npr: interrupted", err=True)
        sys.exit(EXIT_INTERRUPTED)
    except (click.ClickException, click.exceptions.Exit, click.exceptions.Abort, SystemExit):
        raise
    except BrokenPipeError:  # `npr info m.obj | head`: the reader left, nothing is wrong
        sys.stderr.close()
        sys.exit(0)
    except Exception as exc:
        if os.environ.get("NPR_DEBUG"):
            raise
        click.echo(f"npr: internal error: {type(exc).__name__}: {exc} (set NPR_DEBUG=1 for a traceback)", err=True)
        sys.exit(70)


# click >= 8.2 raises this for a group called without a command (older ones print the help)
_NoArgsIsHelp = getattr(click.exceptions, "NoArgsIsHelpError", ())


class OneLineUsageErrors:
    """As the program's entry point: a usage error (bad value, misspelt option, missing
    argument) is one ``npr: error:`` line with click's message and did-you-mean, exit 2, and
    Ctrl-C while parsing is ``npr: interrupted``, exit 130. ``--help`` is unchanged."""

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True, **extra):
        if not standalone_mode:
            return super().main(args, prog_name, complete_var, standalone_mode, **extra)
        try:
            code = super().main(args, prog_name, complete_var, False, **extra)
        except _NoArgsIsHelp as exc:   # a bare ``npr`` or ``npr style``: the help, as click shows it
            exc.show()
            sys.exit(exc.exit_code)
        except click.UsageError as exc:
            click.echo(f"npr: error: {exc.format_message()}", err=True)
            sys.exit(exc.exit_code)
        except click.ClickException as exc:
            exc.show()
            sys.exit(exc.exit_code)
        except (click.exceptions.Abort, KeyboardInterrupt):
            click.echo("npr: interrupted", err=True)
            sys.exit(EXIT_INTERRUPTED)
        # without standalone mode click returns the exit code of --help, --version or
        # ctx.exit(); the commands themselves return None
        sys.exit(code if isinstance(code, int) else 0)


class ReportingCommand(OneLineUsageErrors, click.Command):
    """A command that reports errors as one line also when run on its own."""

    def invoke(self, ctx):
        return run_reporting_errors(lambda: super(ReportingCommand, self).invoke(ctx))


class ReportingGroup(OneLineUsageErrors, click.Group):
    def invoke(self, ctx):
        return run_reporting_errors(lambda: super(ReportingGroup, self).invoke(ctx))


# --- verbosity: -v/--verbose and -q/--quiet, on the ``npr`` group and on the commands ----------

def verbosity_options(f):
    """Add -v/--verbose and -q/--quiet to a command (or the group)."""
    f = click.option("-q", "--quiet", is_flag=True, help="Only errors on stderr: no warnings, no progress line.")(f)
    return click.option("-v", "--verbose", is_flag=True,
                        help="Say on stderr what runs: each stage and its time as it finishes.")(f)


def verbosity(ctx: click.Context) -> str:
    """"quiet", "normal" or "verbose": a command's own -q/-v, else the group's (``npr -q
    render ...``); -q with -v is a usage error."""
    level = "normal"
    for c in reversed(list(_chain(ctx))):   # the root first: the innermost says last
        v, q = bool(c.params.get("verbose")), bool(c.params.get("quiet"))
        if v and q:
            raise click.UsageError("-v/--verbose and -q/--quiet contradict each other: give one", ctx=c)
        if v or q:
            level = "verbose" if v else "quiet"
    return level


def _chain(ctx: click.Context):
    while ctx is not None:
        yield ctx
        ctx = ctx.parent


@contextlib.contextmanager
def quiet_warnings(level: str):
    """With -q, Python warnings are not printed."""
    with warnings.catch_warnings():
        if level == "quiet":
            warnings.simplefilter("ignore")
        yield


# --- standard output and input: -o - and MODEL - ----------------------------------------------

def output_formats(outputs, fmt: str | None, formats=FORMATS, stats_dest: str | None = None) -> list[tuple[str, str]]:
    """(path, format) of every -o. ``-`` is standard output, at most once, and its format is
    --format (required then); the other outputs keep the format their extension names (a name
    without a known one takes --format). Without ``-``, --format must agree with every known
    extension (:func:`format_of`)."""
    piped = [o for o in outputs if o == STDOUT]
    if not piped:
        return [(o, format_of(o, fmt, formats)) for o in outputs]
    if len(piped) > 1:
        raise click.BadParameter("standard output (-) can take one drawing: give -o - once", param_hint="-o")
    if not fmt:
        raise click.UsageError(f"-o - writes to standard output: name its format with --format "
                               f"({', '.join(formats)})")
    if stats_dest == STDOUT:
        raise click.UsageError("-o - and --stats - both write to standard output: give --stats a file")
    if fmt == "png" and _is_terminal(sys.stdout):
        raise click.UsageError("-o - --format png: standard output is a terminal (pipe or redirect it)")
    out = []
    for o in outputs:
        known = Path(o).suffix.lower().lstrip(".") in formats
        out.append((o, fmt if o == STDOUT else format_of(o, None if known else fmt, formats)))
    return out


def check_stdin(model: str, input_format: str | None) -> None:
    """MODEL ``-`` needs --input-format, and --input-format needs MODEL ``-``; standard input must
    not be a terminal (nothing would be piped in)."""
    from nprcli.mesh.stdin import STDIN
    if model != STDIN:
        if input_format:
            raise click.UsageError("--input-format names the format of MODEL - (standard input); "
                                   f"'{model}' has its own extension")
        return
    if not input_format:
        raise click.UsageError("MODEL - reads the model from standard input: name its format with --input-format")
    if _is_terminal(sys.stdin):
        raise click.UsageError("MODEL -: standard input is a terminal (pipe a model in)")


def _is_terminal(stream) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False
