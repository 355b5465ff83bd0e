"""``npr sheet``: a multi-view drawing sheet; and the section-plane option both commands share."""

from __future__ import annotations

import click

from nprcli.cli.options import floats


def planes(ctx, param, value):
    """Callback parsing repeated X,Y,Z,NX,NY,NZ section planes (a non-zero normal)."""
    parse = floats(6)
    out = []
    for v in value or ():
        p = parse(ctx, param, v)
        if not any(p[3:]):
            raise click.BadParameter(f"the normal NX,NY,NZ must not be zero, got '{v}'")
        out.append(p)
    return tuple(out)
