# engrave: ray-traced hatching after Leister (copper-plate engraving). Two families of world
# planes cut the visible surface; the sections are inked with a width that grows with the
# darkness (light from the upper left), so lit areas get thin lines or none.
name: engrave
description: Copper-plate engraving from plane sections (two families), width by darkness.
fills:
  - type: engrave
    light: [-0.6, 0.6, 1.0]
    planes:
      - [1.0, 0.3, 0.2, 0.0, 0.018]
      - [-0.3, 1.0, 0.4, 0.0, 0.026]
    combine: product
    strength: 0.6
    gamma: 1.4
    color: "#1a1a1a"
line_sets:
  - name: outline
    color: black
    thickness: 1.4
