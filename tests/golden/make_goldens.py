"""Write the golden drawings of tests/test_golden.py (``make golden``).

Every bundled style on spot (smooth) and fandisk (creases), as SVG; default and technical also
on suzanne, and as JSON on all three; 400 x 400 px. Each file is what
``npr render MODEL --style STYLE --size 400x400 -o FILE`` writes (one output per run: adding a
JSON output to a run can change its SVG, see test_golden.py). manifest.json records the cases
and the platform and library versions they were made with: the SVGs must be byte-identical
where those are the same, and match within 0.05 px everywhere.

    python tests/golden/make_goldens.py [--check]   # --check: list what would change, write nothing
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
from importlib import metadata
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
MODELS = Path(os.environ.get("NPR_MODELS") or REPO.parent / "shared" / "models")
SIZE = (400, 400)
ALL_STYLES_ON = ("spot", "fandisk")
BASIC = ("default", "technical")
BASIC_ON = ("spot", "fandisk", "suzanne")


def cases() -> list[dict]:
    """[{model, style, format, file}] in a fixed order."""
    from nprcli.style.schema import bundled_names

    out = [(m, s, "svg") for m in ALL_STYLES_ON for s in bundled_names()]
    out += [(m, s, "svg") for m in BASIC_ON if m not in ALL_STYLES_ON for s in BASIC]
    out += [(m, s, "json") for m in BASIC_ON for s in BASIC]
    return [{"model": m, "style": s, "format": f, "file": f"{m}-{s}.{f}"} for m, s, f in out]


def render_case(case: dict) -> bytes:
    """The case's drawing as ``npr render`` writes it."""
    import nprcli

    drawing = nprcli.render(MODELS / f"{case['model']}.obj", style=case["style"], size=SIZE,
                            full_qi=case["format"] == "json")  # as `npr render -o x.json` counts QI
    return drawing.encode(case["format"])


def environment() -> dict:
    """What byte identity depends on: the platform and the numeric libraries."""
    def version(name):
        try:
            return metadata.version(name)
        except metadata.PackageNotFoundError:
            return None
    return {"system": platform.system(), "machine": platform.machine(),
            "python": platform.python_version(), "numpy": version("numpy"), "scipy": version("scipy"),
            "embreex": version("embreex")}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="list the goldens that would change; write nothing")
    args = parser.parse_args(argv)
    todo = cases()
    changed = []
    for case in todo:
        path = HERE / case["file"]
        data = render_case(case)
        if not path.exists() or path.read_bytes() != data:
            changed.append(case["file"])
            if not args.check:
                path.write_bytes(data)
    keep = {c["file"] for c in todo} | {"manifest.json"}
    stale = sorted(p.name for p in HERE.iterdir() if p.suffix in (".svg", ".json") and p.name not in keep)
    manifest = {"size": list(SIZE), "environment": environment(), "cases": todo}
    if not args.check:
        for name in stale:
            (HERE / name).unlink()
        (HERE / "manifest.json").write_text(json.dumps(manifest, indent=1) + "\n")
    total = sum((HERE / c["file"]).stat().st_size for c in todo if (HERE / c["file"]).exists())
    verb = "would change" if args.check else "changed"
    print(f"{len(todo)} goldens in {HERE.relative_to(REPO)} ({total / 1e6:.1f} MB); {verb}: "
          f"{', '.join(changed) or 'none'}" + (f"; stale: {', '.join(stale)}" if stale else ""))
    return 1 if args.check and (changed or stale) else 0


if __name__ == "__main__":
    sys.exit(main())
