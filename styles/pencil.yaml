# pencil: soft graphite look. Strokes taper at both ends, their grey level
# follows the lighting (lit parts lighter), and a little jitter makes the
# thickness and path slightly uneven.
name: pencil
description: Tapered dark-grey strokes, shaded by lighting, lightly jittered.
line_sets:
  - name: pencil
    color: "#262626"
    thickness: 1.8
    pressure:
      shape: taper
      min: 0.25
    lighting:
      direction: [-1.0, 1.0, 1.0]
      mode: brightness
      lit: 0.45
      unlit: 0.0
    jitter:
      thickness: 0.15
      amplitude: 0.4
      wavelength: 30
  - name: suggestive
    # suggestive contours (DeCarlo et al.): the folds a pencil artist adds inside the outline
    select:
      types: [suggestive]
    color: "#555555"
    thickness: 1.1
    pen: 2      # plotter mode: the lighter grey with a pen of its own
    pressure:
      shape: taper
      min: 0.1
    jitter:
      thickness: 0.15
      amplitude: 0.4
      wavelength: 30
