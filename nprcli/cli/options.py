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


def run_reporting_errors(invoke):
    """Run ``invoke()``; an NprError becomes one ``npr: error:`` line and its exit code, any
    other exception one ``npr: internal error:`` line (exit 70) unless NPR_DEBUG is set."""
    try:
        return invoke()
    except NprError as exc:
        click.echo(f"npr: error: {exc}", err=True)
        sys.exit(exc.exit_code)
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


class ReportingCommand(click.Command):
    """A command that reports errors as one line also when run on its own."""

    def invoke(self, ctx):
        return run_reporting_errors(lambda: super(ReportingCommand, self).invoke(ctx))


class ReportingGroup(click.Group):
    def invoke(self, ctx):
        return run_reporting_errors(lambda: super(ReportingGroup, self).invoke(ctx))
