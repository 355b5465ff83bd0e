"""Render every bundled line style on a few models into samples/gallery.png.

Usage: .venv/bin/python samples/make_gallery.py [STYLE ...]  (run from the project root)
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

from PIL import Image, ImageDraw

ROOT = Path(__file__).resolve().parents[1]
MODELS = Path(os.environ.get("NPR_MODELS", ROOT.parent / "shared" / "models"))
NPR = str(Path(sys.executable).parent / "npr")
CELL = 320
LINE_STYLES = ["default", "pencil", "ink", "technical", "sketchy", "plotter", "fade"]
SCENES = [("stanford-bunny.obj", []), ("fandisk.obj", ["--view", "200,30"]), ("spot.obj", ["--view", "120,15"]),
          ("teapot.obj", ["--view", "30,25"])]


def main(styles: list[str], out: Path) -> None:
    grid = Image.new("RGB", (CELL * len(SCENES) + 110, CELL * len(styles)), "white")
    draw = ImageDraw.Draw(grid)
    with tempfile.TemporaryDirectory() as tmp:
        for r, style in enumerate(styles):
            draw.text((8, r * CELL + CELL // 2), style, fill=(0, 0, 0))
            for c, (model, extra) in enumerate(SCENES):
                png = Path(tmp) / f"{style}-{c}.png"
                subprocess.run([NPR, "render", str(MODELS / model), "-o", str(png), "--style", style,
                                "--size", f"{2 * CELL}x{2 * CELL}", *extra], check=True)
                im = Image.open(png).convert("RGBA")
                bg = Image.new("RGBA", im.size, "white")
                bg.alpha_composite(im)
                grid.paste(bg.convert("RGB").resize((CELL, CELL), Image.LANCZOS), (110 + c * CELL, r * CELL))
    grid.save(out)
    print(f"wrote {out}")


if __name__ == "__main__":
    main(sys.argv[1:] or LINE_STYLES, ROOT / "samples" / "gallery.png")
