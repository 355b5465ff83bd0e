# plotter: output for a pen plotter. Constant-width polylines, one SVG layer
# per pen, strokes ordered to reduce pen travel. Pen 1 draws the visible
# outlines, pen 2 the creases.
name: plotter
description: Pen-plotter output; outlines with pen 1, creases with pen 2.
page:
  background: null
plotter:
  enabled: true
  pen_width: 0.35
line_sets:
  - name: outlines
    select:
      types: [contour, silhouette, boundary]
      visibility: visible
    pen: 1
  - name: creases
    select:
      types: [crease]
      visibility: visible
    pen: 2
