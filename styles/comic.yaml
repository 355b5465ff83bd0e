# comic: the lecture's "dark comics" 8x1 texture: 7 black texels and 1 white one, so only the
# parts facing the light (here from the upper left) stay white; heavy black outlines.
name: comic
description: Dark-comics shading (8x1 texture, 7 black and 1 white texel), heavy outlines.
fills:
  - type: toon
    lookup: nearest
    light: [-0.5, 0.5, 1.0]
    texture: ["#000000", "#000000", "#000000", "#000000", "#000000", "#000000", "#000000", "#ffffff"]
line_sets:
  - name: outline
    color: black
    thickness: 2.6
