"""The command line: a thin layer over the library (the only place that imports click)."""

from nprcli.cli.app import main

__all__ = ["main"]
