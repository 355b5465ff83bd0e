"""The text report of a comparison (what ``npr diff`` prints)."""

from __future__ import annotations

import math


def _px(v: float) -> str:
    return "inf" if not math.isfinite(v) else f"{v:.3f}"


def _len(v: float) -> str:
    return f"{v:.1f}"


def _value(v) -> str:
    if isinstance(v, list):
        shown = ", ".join(map(str, v[:6])) + (f", ... ({len(v)} in all)" if len(v) > 6 else "")
        return f"[{shown}]"
    return "-" if v is None else str(v)


def report(c) -> str:
    """Several lines: the verdict, a table per layer and line type, then styling and metadata."""
    verdict = "match" if c.match else "differ"
    lines = [f"{c.a} vs {c.b}: {verdict} at {c.tolerance:g} px (largest deviation {_px(c.max_deviation)} px, "
             f"mean {_px(c.mean_deviation)} px, missing {_len(c.missing_length)} px, extra {_len(c.extra_length)} px)"]
    if c.groups:
        lw = max(5, *(len(g.layer) for g in c.groups))
        tw = max(4, *(len(g.type) for g in c.groups))
        lines.append(f"  {'layer':{lw}s}  {'type':{tw}s}  {'length A':>9s}  {'length B':>9s}  {'max dev':>8s}  "
                     f"{'mean dev':>8s}  {'missing':>8s}  {'extra':>8s}")
        for g in c.groups:
            lines.append(f"  {g.layer:{lw}s}  {g.type:{tw}s}  {_len(g.length_a):>9s}  {_len(g.length_b):>9s}  "
                         f"{_px(g.max_deviation):>8s}  {_px(g.mean_deviation):>8s}  {_len(g.missing_length):>8s}  "
                         f"{_len(g.extra_length):>8s}")
    if c.style:
        counted = "counted (--check-style)" if c.check_style else "not counted"
        lines.append(f"styling differences ({counted}):")
        for s in c.style:
            where = f"layer '{s.layer}'" if s.layer is not None else "page"
            lines.append(f"  {where}: {s.what}: {_value(s.a)} -> {_value(s.b)}")
    if c.meta:
        lines.append("metadata differences: " + "; ".join(f"{k}: {a} -> {b}" for k, (a, b) in c.meta.items()))
    return "\n".join(lines)
