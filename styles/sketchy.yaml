# sketchy: quick hand sketch. Thin, slightly transparent strokes drawn three
# times with visible wobble, so the repeats do not line up.
name: sketchy
description: Wobbly, overdrawn, semi-transparent dark strokes.
line_sets:
  - name: sketch
    color: "#333333"
    thickness: 0.9
    alpha: 0.8
    jitter:
      thickness: 0.3
      amplitude: 2.2
      wavelength: 45
      overdraw: 3
