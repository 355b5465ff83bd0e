"""Normals at face corners, stored once per corner group.

A smooth mesh has one normal per vertex, a CAD part a few per vertex (split at creases). Storing
an (F, 3, 3) array repeats each normal about six times: 180 MB for 2.5M faces, most of a second
to write on a VM that pays for every fresh page. :class:`CornerNormals` keeps the distinct
normals and a label per corner, and indexes like the (F, 3, 3) array it stands for.
"""

from __future__ import annotations

import numpy as np


class CornerNormals:
    """table: (G, 3) unit normals; label: (F, 3) group of each face corner; vertex: (G,) the
    vertex each group belongs to (a group never spans two vertices).

    ``cn[faces]`` is (K, 3, 3), ``cn[faces, k]`` is (K, 3), ``np.asarray(cn)`` is (F, 3, 3).
    """

    def __init__(self, table: np.ndarray, label: np.ndarray, vertex: np.ndarray, per_vertex: bool = False):
        self.table, self.label, self.vertex = table, label, vertex
        self.per_vertex = per_vertex  # one group per vertex, in vertex order (vertex = arange)

    @property
    def shape(self) -> tuple[int, int, int]:
        return (len(self.label), 3, 3)

    def __len__(self) -> int:
        return len(self.label)

    def __getitem__(self, index) -> np.ndarray:
        return self.table[self.label[index]]

    def __array__(self, dtype=None, copy=None) -> np.ndarray:
        out = self.table[self.label]
        return out if dtype is None else out.astype(dtype, copy=False)

    def corners(self, corner_ids: np.ndarray) -> np.ndarray:
        """(K, 3) normals of flat corner ids 3*face + k."""
        return self.table[self.label.reshape(-1)[corner_ids]]

    def view_dot(self, d_group: np.ndarray) -> np.ndarray:
        """(F, 3) per-corner values from (G,) per-group values."""
        return d_group[self.label]

