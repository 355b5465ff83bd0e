# stipple: the model as a white matte surface lit from the upper left, dithered into black
# dots at random (seeded): denser where darker. The dots are vector marks a plotter can draw.
name: stipple
description: Random-dither stippling (black dots, denser where darker) with outlines.
fills:
  - type: stipple
    light: [-0.6, 0.6, 1.0]
    spacing: 2.2
    thickness: 1.6
    gamma: 1.0
line_sets:
  - name: outline
    color: black
    thickness: 1.6
