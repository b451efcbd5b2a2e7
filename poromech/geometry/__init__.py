"""Point clouds on grids, bodies from volume meshes (``mesh``) and closed surfaces (``surfaces``),
named regions of them (``regions``), and peridynamic families (CSR neighbour lists)."""

from .cloud import PointCloud, box_grid, box_mask, grid_from_counts, grid_inside, grid_with_layers
from .families import Families, build_families

__all__ = ["Families", "PointCloud", "box_grid", "box_mask", "build_families", "grid_from_counts", "grid_inside",
           "grid_with_layers"]
