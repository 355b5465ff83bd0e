"""The line types, in the order their codes (``TYPE_CODE``) and outputs use."""

LINE_TYPES = ("contour", "silhouette", "boundary", "crease", "intersection", "suggestive",
              "ridge", "valley", "image-edge", "section")
TYPE_CODE = {name: i for i, name in enumerate(LINE_TYPES)}
