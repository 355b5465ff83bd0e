"""Render the textured / stylized stroke styles on three models into samples/gallery-strokes.png
(rows: styles, columns: models), each cell a 512x512 render shown at full size.

Usage: .venv/bin/python samples/make_gallery_strokes.py [STYLE ...]  (run from the project root)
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
CELL = 512
LABEL = 110
STYLES = ["brush", "charcoal", "stylized"]
MODEL_NAMES = ["stanford-bunny.obj", "fandisk.obj", "spot.obj"]


def main(styles: list[str], out: Path) -> None:
    grid = Image.new("RGB", (LABEL + CELL * len(MODEL_NAMES), 24 + CELL * len(styles)), "white")
    draw = ImageDraw.Draw(grid)
    for c, model in enumerate(MODEL_NAMES):
        draw.text((LABEL + c * CELL + CELL // 2 - 40, 6), model, fill=(0, 0, 0))
    with tempfile.TemporaryDirectory() as tmp:
        for r, style in enumerate(styles):
            draw.text((8, 24 + r * CELL + CELL // 2), style, fill=(0, 0, 0))
            for c, model in enumerate(MODEL_NAMES):
                png = Path(tmp) / f"{style}-{c}.png"
                subprocess.run([NPR, "render", str(MODELS / model), "-o", str(png), "--style", style,
                                "--size", f"{CELL}x{CELL}"], check=True)
                im = Image.open(png).convert("RGBA")
                bg = Image.new("RGBA", im.size, "white")
                bg.alpha_composite(im)
                grid.paste(bg.convert("RGB"), (LABEL + c * CELL, 24 + r * CELL))
    grid.save(out)
    print(f"wrote {out}")


if __name__ == "__main__":
    main(sys.argv[1:] or STYLES, ROOT / "samples" / "gallery-strokes.png")
