"""Figures of the material point (and coupled peridynamic) scenarios: consolidation against Terzaghi, load-displacement
curves of the compressed panel on several meshes (seed 001 Fig. 2b), wave arrivals."""

from __future__ import annotations

import numpy as np

from .style import labelled_curves, new_figure


def consolidation_figure(isochrones: dict[str, np.ndarray], analytic: dict[float, tuple[np.ndarray, np.ndarray]],
                         curve: dict[str, np.ndarray], p0: float, title: str, drained: str = "top", method: str = "MPM",
                         reference: str = "Terzaghi"):
    """Left: pore pressure isochrones (dots: the simulation's points; lines: the ``reference``,
    Terzaghi by default). Right: settlement against time, simulation and reference."""
    fig, (left, right) = new_figure(ncols=2)
    colors = iter(f"C{k}" for k in range(10))
    for tv, (p_ref, y_ref) in analytic.items():
        color = next(colors)
        rows = np.isclose(isochrones["time_factor"], tv)
        left.plot(isochrones["pore_pressure_Pa"][rows] / p0, isochrones["y_m"][rows], ".", color=color, ms=4)
        left.plot(p_ref / p0, y_ref, "-", color=color, lw=1, label=f"$T_v$ = {tv:g}")
    left.set_xlabel("excess pore pressure $p / p_0$ [-]")
    left.set_ylabel(f"height $y$ [m] (drained at the {drained})")
    left.legend(fontsize="small", title=f"dots {method}, lines {reference}", title_fontsize="small")
    left.set_title(f"{title}: isochrones", fontsize="medium")
    right.plot(curve["time_s"], curve["settlement_analytic_m"] * 1e3, "k-", lw=1, label=reference)
    right.plot(curve["time_s"], curve["settlement_m"] * 1e3, "o", ms=3, mfc="none", label=method, markevery=max(len(curve["time_s"]) // 60, 1))
    right.set_xlabel("time [s]")
    right.set_ylabel("settlement [mm]")
    right.invert_yaxis()
    right.legend(fontsize="small")
    right.set_title("settlement", fontsize="medium")
    return fig


def load_displacement(curves: list[tuple[str, dict[str, np.ndarray]]], title: str):
    return labelled_curves(curves, lambda c: c["displacement_m"] * 1e3, lambda c: c["force_N"] / 1e3,
                           "plate displacement [mm]", "plate force [kN per m]", title)


def wave_histories(time: np.ndarray, histories: dict[str, np.ndarray], arrivals: dict[str, float], ylabel: str, title: str):
    """Histories at the probe depths with the predicted arrival times as vertical lines."""
    fig, ax = new_figure(width=6.5)
    for k, (label, values) in enumerate(histories.items()):
        ax.plot(time * 1e3, values, color=f"C{k}", label=label)
    for k, (label, t) in enumerate(arrivals.items()):
        ax.axvline(t * 1e3, color="0.5", ls=":", lw=1)
        ax.annotate(label, (t * 1e3, 0.02 + 0.08 * k), xycoords=("data", "axes fraction"), fontsize="x-small", rotation=90)
    ax.set_xlabel("time [ms]")
    ax.set_ylabel(ylabel)
    ax.legend(fontsize="small")
    ax.set_title(title)
    return fig
