"""Figures of a boundary-value problem (``kind = "problem"``): each plate's force against its
displacement, one line per case and plate."""

from __future__ import annotations

import numpy as np

from .style import new_figure


def plate_curves(curves: list[tuple[str, dict[str, np.ndarray]]], plates: list[str], title: str, reference: float | None = None):
    """The magnitude of each plate's force [kN] against that of its displacement [mm];
    ``reference`` [kN] draws a horizontal line (a closed-form limit load)."""
    fig, ax = new_figure()
    for label, cols in curves:
        for plate in plates:
            name = ", ".join(p for p in (label, plate if len(plates) > 1 else "") if p)
            ax.plot(np.abs(cols[f"{plate}_displacement_m"]) * 1e3, np.abs(cols[f"{plate}_force_N"]) / 1e3, label=name or None)
    if reference is not None:
        ax.axhline(reference, color="0.3", linestyle="--", linewidth=1.0, label="closed form")
    ax.set_xlabel("plate displacement [mm]")
    ax.set_ylabel("plate force [kN] (per plane-strain thickness in 2-D)")
    ax.set_title(title)
    if any(line.get_label() and not line.get_label().startswith("_") for line in ax.get_lines()):
        ax.legend(fontsize="small")
    return fig


def pressure_curves(curves: list[tuple[str, dict[str, np.ndarray]]], regions: list[str], title: str):
    """The mean pore pressure [kPa, compression positive] of each region against time [s], one
    line per case and region."""
    fig, ax = new_figure()
    for label, cols in curves:
        for region in regions:
            name = ", ".join(p for p in (label, region) if p)
            ax.plot(cols["time_s"], cols[f"{region}_pore_pressure_Pa"] / 1e3, label=name)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("mean pore pressure [kPa]")
    ax.set_title(title)
    ax.legend(fontsize="small")
    return fig


def settlement_curves(curves: list[tuple[str, dict[str, np.ndarray]]], plates: list[str], title: str):
    """The magnitude of each plate's displacement [mm] against time [s] (a consolidation
    curve), one line per case and plate."""
    fig, ax = new_figure()
    for label, cols in curves:
        for plate in plates:
            name = ", ".join(p for p in (label, plate if len(plates) > 1 else "") if p)
            ax.plot(cols["time_s"], np.abs(cols[f"{plate}_displacement_m"]) * 1e3, marker=".", label=name or None)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("plate displacement [mm]")
    ax.set_title(title)
    if any(line.get_label() and not line.get_label().startswith("_") for line in ax.get_lines()):
        ax.legend(fontsize="small")
    return fig
