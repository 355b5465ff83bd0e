"""Styling differences between two drawings: layer names, colours, widths, opacity, the page.
Reported beside the geometry; ``npr diff --check-style`` makes them count."""

from __future__ import annotations

from dataclasses import dataclass

from nprcli.compare.lines import DrawingLines, LayerLines

_WIDTH_RTOL = 1e-3


@dataclass
class StyleDifference:
    """layer: the layer's name in A (None for the page); what: ``name``, ``colors``, ``width``,
    ``opacity``, ``layer`` (present in one drawing only), ``size`` or ``background``; a, b: the
    values in A and B (for colours, those only in A and only in B)."""

    layer: str | None
    what: str
    a: object
    b: object

    def to_dict(self) -> dict:
        return {"layer": self.layer, "what": self.what, "a": self.a, "b": self.b}


def layer_differences(a: LayerLines | None, b: LayerLines | None) -> list[StyleDifference]:
    """How a layer of A and its counterpart in B (None: there is none) are styled differently."""
    if a is None or b is None:
        return [StyleDifference((a or b).name, "layer", a and a.name, b and b.name)]
    out = []
    if a.name != b.name:
        out.append(StyleDifference(a.name, "name", a.name, b.name))
    if a.colors != b.colors:
        out.append(StyleDifference(a.name, "colors", sorted(a.colors - b.colors), sorted(b.colors - a.colors)))
    wa, wb = a.width, b.width
    if (wa is None) != (wb is None) or (wa is not None and abs(wa - wb) > _WIDTH_RTOL * max(wa, wb, 1e-9)):
        out.append(StyleDifference(a.name, "width", _round(wa), _round(wb)))
    if a.opacities != b.opacities:
        out.append(StyleDifference(a.name, "opacity", sorted(a.opacities), sorted(b.opacities)))
    return out


def page_differences(a: DrawingLines, b: DrawingLines) -> list[StyleDifference]:
    out = []
    if (a.width, a.height) != (b.width, b.height):
        out.append(StyleDifference(None, "size", f"{a.width:g} x {a.height:g} px", f"{b.width:g} x {b.height:g} px"))
    for key in sorted(set(a.page) & set(b.page)):
        if a.page[key] != b.page[key]:
            out.append(StyleDifference(None, key, a.page[key], b.page[key]))
    return out


def meta_differences(a: DrawingLines, b: DrawingLines) -> dict:
    """{key: [value in A, value in B]} of the metadata that differs (model, style hash, ...)."""
    keys = sorted(set(a.meta) | set(b.meta))
    return {k: [a.meta.get(k), b.meta.get(k)] for k in keys if str(a.meta.get(k)) != str(b.meta.get(k))}


def _round(w: float | None) -> float | None:
    return None if w is None else round(w, 4)
