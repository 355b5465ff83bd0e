# toon-highlight: the lecture's "shadow & highlight" 16x1 texture: 8 shadow texels, 6 diffuse
# texels and 2 highlight texels, looked up (nearest) by max(L.n, 0) of a headlight.
name: toon-highlight
description: Three-tone cel shading (shadow, diffuse, highlight) from a 16x1 texture, outlines.
fills:
  - type: toon
    lookup: nearest
    texture: ["#3a6ea5", "#3a6ea5", "#3a6ea5", "#3a6ea5", "#3a6ea5", "#3a6ea5", "#3a6ea5", "#3a6ea5",
              "#6fa3d8", "#6fa3d8", "#6fa3d8", "#6fa3d8", "#6fa3d8", "#6fa3d8",
              "#eef6ff", "#eef6ff"]
line_sets:
  - name: outline
    color: black
    thickness: 2.0
