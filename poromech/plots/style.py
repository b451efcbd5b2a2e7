"""One place for the figure look shared by every recipe (headless backend, size, grid)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def new_figure(width: float = 5.5, height: float = 4.0, ncols: int = 1, nrows: int = 1):
    fig, ax = plt.subplots(nrows, ncols, figsize=(width * ncols, height * nrows), constrained_layout=True)
    for a in (ax.flat if hasattr(ax, "flat") else [ax]):
        a.grid(True, alpha=0.3)
    return fig, ax
