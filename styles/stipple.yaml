# stipple: the model as a white matte surface lit from the upper left, dithered into black
# dots at random (seeded): denser where darker. The dots are vector marks a plotter can draw.
name: stipple
description: Random-dither stippling (black dots, denser where darker) with outlines.
fills:
  - type: stipple
    light: [-0.6, 0.6, 1.0]
    spacing: 3.0
    thickness: 1.3
    gamma: 0.9
line_sets:
  - name: outline
    color: black
    thickness: 1.5
