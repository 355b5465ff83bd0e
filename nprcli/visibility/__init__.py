"""Visibility: the sweep-line split into elementary segments, one Embree ray per segment
(quantitative invisibility), the cheaper z-buffer and Appel variants, and strokes (runs of
equal QI)."""
