# stylized: stylized edges by turning angle. The polyline is simplified, then
# each edge E1 is drawn as an arc bulging left (E1.E2 < -cos 45 deg with the
# next edge E2: a sharp turn-back), a straight line, or an arc bulging right
# (E1.E2 > cos 45 deg: it carries on straight); 30% of the edges get a shape
# at random (seeded). The arcs are real geometry (SVG polylines too, so a
# plotter draws them). Felt-pen ink texture in PNG; in SVG the outline width
# follows the texture's profile instead.
name: stylized
description: Edges drawn as left/straight/right arcs by turning angle, felt-pen ink.
line_sets:
  - name: stylized
    color: "#1e1e28"
    thickness: 3.2
    simplify: 2.5
    stroke_shape:
      type: turning
      angle: 45
      randomness: 0.3
      bulge: 0.15
      max_edge: 12
    jitter:
      thickness: 0.15
      wavelength: 30
    texture:
      type: felt
