"""Click pieces shared by the commands: option parsers and one-line error handling."""

from __future__ import annotations

import os
import sys

import click

from nprcli.errors import NprError
from nprcli.output.formats import format_of  # noqa: F401  (the commands name formats by path)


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
