"""Feature lines in object space: contours, mesh edges (silhouettes, boundaries, creases),
intersections, suggestive contours, ridges and valleys, the randomized silhouette search,
chaining and clipping; and image-space edges on a G-buffer."""
