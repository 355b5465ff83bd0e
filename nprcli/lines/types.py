"""The line types, in the order their codes (``TYPE_CODE``) and outputs use.

``fold``: the mesh silhouette along a sharp edge that is not a drawn crease (a scan's noise
spike, a low-poly model's small detail). Normals are split there, so no smooth contour runs
across; the fold is the outline in its place, always an occluder, drawn only when a line set
asks for it (scans fold in many tiny places)."""

LINE_TYPES = ("contour", "silhouette", "boundary", "crease", "intersection", "suggestive",
              "ridge", "valley", "image-edge", "section", "fold")
TYPE_CODE = {name: i for i, name in enumerate(LINE_TYPES)}
