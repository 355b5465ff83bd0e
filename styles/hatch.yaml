# hatch: particle hatching with the light at the camera. Hatches of constant world length run
# across the view ((x - C) x n), denser where the surface turns away; outlines on top.
name: hatch
description: Real-time particle hatching (light at the camera), visible hatches only, outlines.
fills:
  - type: hatch
    spacing: 5.0
    thickness: 0.8
    length: 0.035
    max_piece: 4.0
    bright: 0.8
    gamma: 0.8
line_sets:
  - name: outline
    color: black
    thickness: 1.6
