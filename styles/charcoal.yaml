# charcoal: soft charcoal stick. Broad dark strokes with coarse grain, blotches
# and broken ragged edges, slightly uneven in width and path (PNG: the texture
# is mapped on each stroke's strip mesh). SVG cannot texture strokes: there
# each stroke is an outline whose width follows the texture's profile.
name: charcoal
description: Broad grainy charcoal strokes with ragged edges.
line_sets:
  - name: charcoal
    color: "#1c1c1c"
    thickness: 7.0
    alpha: 0.92
    pressure:
      shape: taper
      min: 0.4
    jitter:
      thickness: 0.25
      amplitude: 0.6
      wavelength: 40
    texture:
      type: charcoal
      seed: 2
