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


@click.command()
@click.argument("model")
@click.option("-o", "--output", "outputs", multiple=True, required=True,
              help="Output file (.svg, .png, .json); repeat for several.")
@click.option("--views", default="front,top,right,iso", show_default=True,
              help="Comma list of views: front, back, top, bottom, left, right, iso.")
@click.option("--projection", type=click.Choice(["first", "third"]), default="first", show_default=True,
              help="first: first-angle (ISO: the top view below the front); third: third-angle (ASME: above).")
@click.option("--page", "paper", default="a3", show_default=True, help="Paper: a0-a5, letter, legal, tabloid or WxHmm.")
@click.option("--portrait", is_flag=True, help="The paper's long side up (default: landscape).")
@click.option("--scale", default=None, help="Drawing scale A:B (model units are mm), e.g. 1:2 or 5:1; "
              "default: the largest standard scale that fits.")
@click.option("--style", default="technical", show_default=True, help="Bundled style name or a style file.")
@click.option("--section", "sections", multiple=True, callback=planes, metavar="X,Y,Z,NX,NY,NZ",
              help="Section plane (repeatable), as for npr render: every view shows the cut part.")
def sheet(model, outputs, views, projection, paper, portrait, scale, style, sections):
    """Lay out orthographic views of MODEL on a drawing sheet at one scale, by first- or
    third-angle projection, each view an exact hidden-line drawing in a layer of its own, with
    the view names, the scale and the projection lettered."""
    from pathlib import Path

    from nprcli.mesh.section import sectioned
    from nprcli.output.atomic import write_atomic
    from nprcli.output.formats import format_of
    from nprcli.request import load_model, with_sections
    from nprcli.sheet import make_sheet, parse_scale
    from nprcli.stats import Stats
    from nprcli.style.schema import load_style

    st = with_sections(load_style(style), list(sections) or None)
    names = [v.strip().lower() for v in views.split(",") if v.strip()]
    if not names:
        raise click.BadParameter("give at least one view", param_hint="--views")
    outs = [(o, format_of(o, None)) for o in outputs]
    mesh = sectioned(load_model(model, Stats()), st.sections)
    drawing = make_sheet(mesh, _uncut(st), names, projection, paper, not portrait,
                         parse_scale(scale) if scale else None, Path(model).stem)
    for path, fmt in outs:
        write_atomic(path, drawing.encode(fmt))


def _uncut(style):
    """The style without its section planes (the sheet's mesh is cut once, before the views),
    and with the cut faces hatched when the style has no section-hatch fill of its own."""
    import dataclasses

    from nprcli.style.schema import Fill
    fills = list(style.fills)
    if style.sections and not any(f.type == "section-hatch" for f in fills):
        fills.append(Fill(type="section-hatch", thickness=0.6))
    return dataclasses.replace(style, sections=[], fills=fills)
