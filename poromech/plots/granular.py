"""Figures of contact-force statistics (seed 002 Figs. 5B and A.1)."""

from __future__ import annotations

import numpy as np

from .style import new_figure


def force_share(percentiles: np.ndarray, contact_share: np.ndarray, force_share: np.ndarray, title: str = ""):
    fig, ax = new_figure()
    ax.plot(percentiles, contact_share * 100, "o-", label="share of contacts")
    ax.plot(percentiles, force_share * 100, "s-", label="share of the total force")
    ax.set_xlabel("force percentile [%]")
    ax.set_ylabel("carried by contacts above it [%]")
    ax.legend(fontsize="small")
    ax.set_title(title or "Force chains: strong contacts")
    return fig


def force_orientation(angle_deg: np.ndarray, magnitude: np.ndarray, title: str = ""):
    fig, ax = new_figure()
    ax.plot(angle_deg, magnitude, "o", ms=3, mfc="none")
    ax.set_xlabel("angle between contact normal and loading direction [deg]")
    ax.set_ylabel("contact force magnitude [N]")
    ax.set_xlim(0, 90)
    ax.set_title(title or "Contact forces against orientation")
    return fig
