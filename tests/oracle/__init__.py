"""An exact hidden-line oracle for flat-faced solids, independent of ``nprcli``.

``solids`` builds closed, outward-wound triangle meshes in numpy and writes them as OBJ files;
``hidden_lines`` finds their feature edges, decides visibility with one ray per sample
(vectorized Moller-Trumbore against every triangle) and compares a drawing with the result.
Nothing here imports ``nprcli``: the oracle shares no code with the renderer it checks.
"""
