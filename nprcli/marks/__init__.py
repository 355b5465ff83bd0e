"""Marks: stroke outlines, textured strip meshes, stroke textures, turning-angle shapes."""
