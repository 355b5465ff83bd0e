# fade: depth cue. Lines get thinner and lighter with distance from the
# camera, from the nearest to the farthest point of the model.
name: fade
description: Thickness and brightness fade with camera distance.
line_sets:
  - name: fade
    color: black
    thickness: 1.5
    distance:
      thickness: [1.6, 0.3]
      brightness: [0.0, 0.75]
