# default: plain black 1.5 px visible lines (contours, silhouettes, boundaries, creases).
# The same as running without --style; a starting point for your own styles.
name: default
description: Plain black 1.5 px visible lines.
line_sets:
  - name: visible
    color: black
    thickness: 1.5
