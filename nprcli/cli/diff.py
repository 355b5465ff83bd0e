"""``npr diff A B``: compare two drawings geometrically (see nprcli.compare)."""

from __future__ import annotations

import json

import click

from nprcli.compare import DEFAULT_TOLERANCE
from nprcli.errors import NprError


@click.command("diff")
@click.argument("a")
@click.argument("b")
@click.option("--tolerance", type=click.FloatRange(min=0), default=DEFAULT_TOLERANCE, show_default=True,
              help="Largest distance in px between a line and its counterpart that still matches.")
@click.option("--out", "out", default=None, help="Write an overlay PNG: lines only in A red, only in B blue, "
              "shared grey.")
@click.option("--json", "as_json", is_flag=True, help="Print the figures as JSON.")
@click.option("--check-style", is_flag=True, help="Styling differences (colours, widths, layer names, page) "
              "also make the drawings differ.")
def diff(a, b, tolerance, out, as_json, check_style):
    """Compare drawings A and B (npr SVG or JSON) geometrically.

    Every line of each is looked for in the other, per layer and (JSON) line type: reports the
    largest and mean deviation in px, and the length of A farther than the tolerance from B
    (missing) and of B from A (extra). Styling differences are listed separately. Exit status 0
    when they match within the tolerance, 1 when they differ, 2 on bad input.
    """
    from nprcli.compare import compare, read_drawing
    from nprcli.compare.report import report

    if out and not out.lower().endswith(".png"):
        raise NprError(f"{out}: the overlay is a PNG image (name it .png)")
    result = compare(read_drawing(a), read_drawing(b), tolerance, check_style=check_style)
    if out:
        from nprcli.compare.overlay import overlay_png
        from nprcli.output.atomic import write_atomic

        write_atomic(out, overlay_png(result))
    click.echo(json.dumps(result.to_dict(), indent=2) if as_json else report(result))
    if not result.match:
        raise click.exceptions.Exit(1)
