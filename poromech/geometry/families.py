"""Peridynamic families: every point's neighbours within the horizon, as CSR lists.

Built with SciPy's KD-tree. Bonds cut by the horizon sphere get a partial-volume factor (the
common linear correction, e.g. Seleson 2014): ``beta = 1`` for ``|xi| <= delta - dx/2``,
``beta = (delta + dx/2 - |xi|) / dx`` up to ``delta + dx/2``, 0 beyond; ``exact_horizon=True``
keeps only ``|xi| <= delta`` with ``beta = 1`` (the convention of LAMMPS' peri styles).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from .cloud import PointCloud


@dataclass(frozen=True)
class Families:
    offsets: np.ndarray  # (N + 1,) int64: bonds of point i are offsets[i]:offsets[i+1]
    neighbors: np.ndarray  # (B,) int64
    bonds: np.ndarray  # (B, d) reference bond vectors xi = x_j - x_i [m]
    lengths: np.ndarray  # (B,) |xi| [m]
    volume_fraction: np.ndarray  # (B,) partial-volume factor beta [-]
    horizon: float

    @property
    def size(self) -> int:
        """The number of bonds (each pair counted from both ends)."""
        return int(self.neighbors.shape[0])

    def counts(self) -> np.ndarray:
        """The number of bonds of each point."""
        return np.diff(self.offsets)

    def owners(self) -> np.ndarray:
        """The point each bond belongs to (B,)."""
        return np.repeat(np.arange(self.offsets.size - 1), self.counts())

    def without(self, cut: np.ndarray) -> "Families":
        """The families without the bonds of ``cut`` (B,) bool."""
        keep = ~np.asarray(cut, dtype=bool)
        offsets = np.zeros_like(self.offsets)
        offsets[1:] = np.cumsum(np.bincount(self.owners()[keep], minlength=self.offsets.size - 1))
        return Families(offsets, self.neighbors[keep], self.bonds[keep], self.lengths[keep], self.volume_fraction[keep],
                        self.horizon)


def bonds_per_lattice_point(horizon_over_spacing: float, dimension: int, exact_horizon: bool = False) -> int:
    """Neighbours of an interior point of a regular grid (spacing 1) within the reach that
    :func:`build_families` uses: an upper bound of the mean bonds per point, for size estimates."""
    reach = horizon_over_spacing if exact_horizon else horizon_over_spacing + 0.5
    r = int(math.floor(reach * (1.0 + 1e-12)))
    axis = np.arange(-r, r + 1, dtype=float)
    squared = sum(np.meshgrid(*([axis ** 2] * dimension), indexing="ij"))
    return int(np.count_nonzero(squared <= (reach * (1.0 + 1e-12)) ** 2)) - 1


def build_families(cloud: PointCloud, horizon: float, exact_horizon: bool = False) -> Families:
    """The families of ``cloud``: every point's neighbours within ``horizon`` [m] (a SciPy KD-tree),
    with reference bond vectors, lengths and partial-volume factors beta (the share of a
    neighbour's cell inside the horizon, falling linearly from 1 to 0 across one spacing centred
    on the horizon; with ``exact_horizon`` a neighbour within the horizon counts whole). The
    horizon must exceed the spacing."""
    dx = cloud.spacing
    if not horizon > dx:
        raise ValueError(f"the horizon ({horizon:g} m) must exceed the grid spacing ({dx:g} m); usually about 3 spacings")
    reach = horizon if exact_horizon else horizon + 0.5 * dx
    tree = cKDTree(cloud.positions)
    pairs = tree.query_pairs(reach * (1.0 + 1e-12), output_type="ndarray")
    i = np.concatenate([pairs[:, 0], pairs[:, 1]])
    j = np.concatenate([pairs[:, 1], pairs[:, 0]])
    order = np.lexsort((j, i))
    i, j = i[order], j[order]
    bonds = cloud.positions[j] - cloud.positions[i]
    lengths = np.linalg.norm(bonds, axis=1)
    if exact_horizon:
        beta = np.ones_like(lengths)
    else:
        beta = np.clip((horizon + 0.5 * dx - lengths) / dx, 0.0, 1.0)
    keep = beta > 0.0
    i, j, bonds, lengths, beta = i[keep], j[keep], bonds[keep], lengths[keep], beta[keep]
    offsets = np.zeros(cloud.size + 1, dtype=np.int64)
    np.add.at(offsets, i + 1, 1)
    offsets = np.cumsum(offsets)
    return Families(offsets, j.astype(np.int64), bonds, lengths, beta, float(horizon))
