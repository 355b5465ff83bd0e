"""Gallery of the bundled fill styles: rows = styles, columns = models, 256 px cells.

Run from the repository root: .venv/bin/python samples/make_gallery_fills.py
(models from ../shared/models or $NPR_MODELS). Writes samples/gallery-fills.png.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

from PIL import Image, ImageDraw

REPO = Path(__file__).resolve().parents[1]
MODELS = Path(os.environ.get("NPR_MODELS") or REPO.parent / "shared" / "models")
STYLES = ["toon", "toon-highlight", "comic", "sketch", "stipple", "hatch", "engrave"]
NAMES = ["stanford-bunny", "fandisk", "spot", "teapot"]
CELL, RENDER, LABEL_W, HEAD_H = 256, 512, 110, 22


def main() -> None:
    npr = Path(sys.executable).parent / "npr"
    cmd = [str(npr)] if npr.exists() else [sys.executable, "-m", "nprcli.cli.app"]
    sheet = Image.new("RGB", (LABEL_W + CELL * len(NAMES), HEAD_H + CELL * len(STYLES)), "white")
    draw = ImageDraw.Draw(sheet)
    for c, name in enumerate(NAMES):
        draw.text((LABEL_W + c * CELL + 8, 5), name, fill="black")
    with tempfile.TemporaryDirectory() as tmp:
        for r, style in enumerate(STYLES):
            draw.text((8, HEAD_H + r * CELL + CELL // 2 - 6), style, fill="black")
            for c, name in enumerate(NAMES):
                out = Path(tmp) / f"{style}-{name}.png"
                subprocess.run(cmd + ["render", str(MODELS / f"{name}.obj"), "-o", str(out), "--style", style,
                                      "--size", f"{RENDER}x{RENDER}"], check=True, cwd=REPO)
                img = Image.open(out).convert("RGBA")
                bg = Image.new("RGBA", img.size, "white")
                cell = Image.alpha_composite(bg, img).convert("RGB").resize((CELL, CELL), Image.LANCZOS)
                sheet.paste(cell, (LABEL_W + c * CELL, HEAD_H + r * CELL))
    dest = REPO / "samples" / "gallery-fills.png"
    sheet.save(dest, optimize=True)
    print(dest)


if __name__ == "__main__":
    main()
