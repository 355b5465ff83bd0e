# ink: brush-pen look. Black strokes that are thin where the surface faces
# the light and thick in shadow.
name: ink
description: Black strokes, thin where lit and thick where unlit.
line_sets:
  - name: ink
    color: black
    thickness: 1.8
    lighting:
      direction: [-1.0, 1.0, 1.0]
      mode: thickness
      lit: 0.4
      unlit: 2.2
