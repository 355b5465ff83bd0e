"""Styles: the YAML schema and its loader (errors with key paths and lines), and the shaders
that turn strokes into styled marks."""
