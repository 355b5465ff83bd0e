# brush: ink-brush look. Thick near-black strokes that taper at both ends and
# swell in shadow, textured with bristle streaks and dry-brush gaps (PNG: the
# texture is mapped on each stroke's strip mesh). SVG cannot texture strokes:
# there each stroke is an outline whose width follows the texture's profile.
name: brush
description: Thick tapered brush strokes with a bristle texture.
line_sets:
  - name: brush
    color: "#141414"
    thickness: 6.0
    pressure:
      shape: taper
      min: 0.15
    lighting:
      direction: [-1.0, 1.0, 1.0]
      mode: thickness
      lit: 0.5
      unlit: 1.5
    simplify: 0.3
    texture:
      type: brush
      seed: 1
