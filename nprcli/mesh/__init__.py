"""Meshes: loading (OBJ/OFF by our own parser, the rest through trimesh), cleaning, topology,
corner normals, adaptive refinement near contours, curvature."""
