"""Outputs: SVG, PNG and JSON from one drawing, written atomically."""
