# technical: engineering-drawing look. Uniform 1.2 px black visible lines,
# plus intersection lines where parts pass through each other, and hidden lines drawn
# thin, grey and dashed.
name: technical
description: Uniform black visible lines and dashed grey hidden lines.
line_sets:
  - name: visible
    select:
      types: [contour, silhouette, boundary, crease, intersection]
      visibility: visible
    color: black
    thickness: 1.2
    cap: butt
  - name: hidden
    select:
      types: [contour, silhouette, boundary, crease]
      visibility: hidden
    color: "#808080"
    thickness: 0.7
    cap: butt
    pen: 2      # plotter mode: grey hidden lines with a pen of their own
    dash:
      dash: 5
      gap: 3
