# sketch: pencil shading after Lake et al. A table of stroke textures of increasing density
# (random strokes, seeded) is picked by the brightness, over a paper texture; textures are
# screen-projected ("shower door" in animation). PNG only; pencil outlines on top.
name: sketch
description: Pencil sketch from a table of stroke textures over paper (PNG), pencil outlines.
fills:
  - type: sketch
    light: [-0.6, 0.6, 1.0]
    levels: 8
    tile: 128
    color: "#2e2e33"
    gamma: 0.9
line_sets:
  - name: pencil
    color: "#2a2a2a"
    thickness: 1.4
    pressure:
      shape: taper
      min: 0.3
    jitter:
      thickness: 0.15
      amplitude: 0.5
      wavelength: 30
