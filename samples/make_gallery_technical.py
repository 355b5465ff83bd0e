"""Gallery of the technical-drawing features: a part cut in half (section lines and hatching),
an assembly drawn by material, and a multi-view sheet.

Run from the repository root: .venv/bin/python samples/make_gallery_technical.py
(models from ../shared/models or $NPR_MODELS). Writes samples/assembly.obj (the assembly, made
here) and samples/gallery-technical.png.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import yaml
from PIL import Image, ImageDraw

REPO = Path(__file__).resolve().parents[1]
MODELS = Path(os.environ.get("NPR_MODELS") or REPO.parent / "shared" / "models")
CELL_H, HEAD_H = 520, 26

CUT_STYLE = {
    "name": "cut",
    "line_sets": [
        {"name": "visible", "select": {"types": ["contour", "crease", "boundary", "section"]},
         "thickness": 1.6, "cap": "butt"},
        {"name": "hidden", "select": {"types": ["contour", "crease", "boundary"], "visibility": "hidden"},
         "color": "#9a9a9a", "thickness": 0.8, "cap": "butt", "dash": {"dash": 5, "gap": 3}},
    ],
    "fills": [{"type": "section-hatch", "spacing_mm": 1.6, "thickness": 0.8}],
}
MATERIALS = {"steel": ("#1d3f7a", "#c9d6ea"), "brass": ("#8a5a00", "#f0d79a"), "rubber": ("#2f5a2a", "#b8d8a8")}
ASSEMBLY_STYLE = {
    "name": "assembly",
    "line_sets": [{"name": m, "select": {"types": ["contour", "crease", "boundary", "section", "intersection"],
                                         "materials": [m]}, "color": ink, "thickness": 1.5}
                  for m, (ink, _) in MATERIALS.items()],
    "fills": [{"type": "toon", "materials": [m], "material": paint, "ambient": 0.75, "diffuse": 0.25,
               "light": [-0.5, 0.8, 0.6]}
              for m, (_, paint) in MATERIALS.items()]
             + [{"type": "section-hatch", "spacing_mm": 2.0, "thickness": 0.8}],
}


def write_assembly(path: Path) -> None:
    """A flange: a steel base plate with four steel bolts, a brass boss and a rubber ring,
    each an OBJ object with its material (usemtl)."""
    import trimesh

    parts = []
    plate = trimesh.creation.box((90.0, 10.0, 60.0))
    parts.append(("plate", "steel", plate))
    boss = trimesh.creation.cylinder(radius=14.0, height=34.0, sections=64)
    boss.apply_transform(trimesh.transformations.rotation_matrix(-np.pi / 2, (1, 0, 0)))
    boss.apply_translation((0.0, 22.0, 0.0))
    parts.append(("boss", "brass", boss))
    ring = trimesh.creation.annulus(r_min=14.0, r_max=22.0, height=6.0, sections=64)
    ring.apply_transform(trimesh.transformations.rotation_matrix(-np.pi / 2, (1, 0, 0)))
    ring.apply_translation((0.0, 8.0, 0.0))
    parts.append(("ring", "rubber", ring))
    for k, (x, z) in enumerate(((-35, -20), (35, -20), (-35, 20), (35, 20))):
        bolt = trimesh.creation.cylinder(radius=5.0, height=6.0, sections=6)
        bolt.apply_transform(trimesh.transformations.rotation_matrix(-np.pi / 2, (1, 0, 0)))
        bolt.apply_translation((x, 8.0, z))
        parts.append((f"bolt{k + 1}", "steel", bolt))
    lines, base = ["# a flange assembly for npr's gallery (samples/make_gallery_technical.py)"], 0
    for name, mat, m in parts:
        lines += [f"o {name}", f"usemtl {mat}"]
        lines += [f"v {x:.6g} {y:.6g} {z:.6g}" for x, y, z in np.asarray(m.vertices).tolist()]
        lines += [f"f {a + 1 + base} {b + 1 + base} {c + 1 + base}" for a, b, c in np.asarray(m.faces).tolist()]
        base += len(m.vertices)
    path.write_text("\n".join(lines) + "\n")


def main() -> None:
    npr = Path(sys.executable).parent / "npr"
    cmd = [str(npr)] if npr.exists() else [sys.executable, "-m", "nprcli.cli"]
    assembly = REPO / "samples" / "assembly.obj"
    write_assembly(assembly)
    panels = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for name, style in (("cut", CUT_STYLE), ("assembly", ASSEMBLY_STYLE)):
            (tmp / f"{name}.yaml").write_text(yaml.safe_dump(style))
        # a part cut in half: fertility (genus 4) with its front half removed
        subprocess.run(cmd + ["render", str(MODELS / "fertility.obj"), "-o", str(tmp / "cut.png"),
                              "--style", str(tmp / "cut.yaml"), "--section", "24,-4,0,1,0,1",
                              "--view", "60,25", "--size", "560x520"], check=True, cwd=REPO)
        panels.append(("a part cut in half: section lines, hatching, hidden lines", tmp / "cut.png"))
        # an assembly coloured by material, its front half cut away
        subprocess.run(cmd + ["render", str(assembly), "-o", str(tmp / "assembly.png"), "--style",
                              str(tmp / "assembly.yaml"), "--section", "0,0,0,0,0,1",
                              "--view", "35,28", "--size", "700x520"], check=True, cwd=REPO)
        panels.append(("an assembly by material (steel, brass, rubber), cut in half", tmp / "assembly.png"))
        subprocess.run(cmd + ["sheet", str(MODELS / "fandisk.obj"), "-o", str(tmp / "sheet.png"), "--projection",
                              "third", "--page", "a3"], check=True, cwd=REPO)
        panels.append(("npr sheet fandisk.obj --projection third --page a3", tmp / "sheet.png"))
        images = []
        for _, p in panels:
            img = Image.open(p).convert("RGBA")
            bg = Image.new("RGBA", img.size, "white")
            img = Image.alpha_composite(bg, img).convert("RGB")
            images.append(img.resize((round(img.width * CELL_H / img.height), CELL_H), Image.LANCZOS))
    width = sum(im.width for im in images)
    out = Image.new("RGB", (width, CELL_H + HEAD_H), "white")
    draw = ImageDraw.Draw(out)
    x = 0
    for (label, _), im in zip(panels, images):
        out.paste(im, (x, HEAD_H))
        draw.text((x + 10, 7), label, fill="black")
        x += im.width
    dest = REPO / "samples" / "gallery-technical.png"
    out.save(dest, optimize=True)
    print(dest)


if __name__ == "__main__":
    main()
