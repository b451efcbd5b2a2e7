"""Figures of the peridynamic compression test: load curves (seed 000 Figs. 9, 13) and contour
panels of point fields in the deformed configuration (Figs. 3-8, 11-12); the flow column's
profiles; the drying layer's damage and drying curve."""

from __future__ import annotations

import numpy as np

from .style import labelled_curves, new_figure

LABELS = {
    "specific_volume": "specific volume $v$ [-]",
    "plastic_volumetric_strain": "plastic volumetric strain (compression +) [-]",
    "effective_preconsolidation_pressure_Pa": "effective preconsolidation pressure $|\\bar p_c|$ [kPa]",
    "plastic_shear_strain": "plastic shear strain [-]",
    "pore_pressure_Pa": "pore-water pressure $p_w$ (compression +) [kPa]",
    "discontinuity_jump_m": "displacement jump $|[u]|$ [m]",
}


def load_curves(curves: list[tuple[str, dict[str, np.ndarray]]], title: str):
    """Platen stress [kPa] against axial strain [%], one curve per case (suction, mesh)."""
    return labelled_curves(curves, lambda c: c["axial_strain"] * 100, lambda c: c["axial_stress_Pa"] / 1e3,
                           "axial strain [%]", "axial stress (platen) [kPa]", title)


def contour_panels(panels: list[tuple[str, np.ndarray, np.ndarray]], name: str, spacing):
    """One panel per (title, deformed xy, values); square markers about one point spacing wide
    (``spacing`` one value, or one per panel)."""
    n = len(panels)
    ncols = min(n, 3)
    nrows = int(np.ceil(n / ncols))
    fig, axes = new_figure(width=3.2, height=5.0, ncols=ncols, nrows=nrows)
    axes = np.atleast_1d(axes).ravel()
    scale = 1e-3 if name.endswith("_Pa") else 1.0
    values = np.concatenate([v for _, _, v in panels]) * scale
    vmin, vmax = float(np.min(values)), float(np.max(values))
    if vmax <= vmin:
        vmax = vmin + 1e-12
    spacings = np.broadcast_to(np.asarray(spacing, dtype=float), (n,))
    for ax, (title, xy, v), dx in zip(axes, panels, spacings):
        extent = np.ptp(xy[:, 1]) or 1.0
        size = (72.0 * 4.6 * dx / extent) ** 2  # marker area in points^2 for one spacing
        sc = ax.scatter(xy[:, 0] * 100, xy[:, 1] * 100, c=v * scale, s=size, marker="s", cmap="viridis", vmin=vmin, vmax=vmax, linewidths=0)
        ax.set_aspect("equal")
        ax.set_title(title, fontsize="small")
        ax.set_xlabel("x [cm]")
        ax.set_ylabel("y [cm]")
        ax.grid(False)
    for ax in axes[n:]:
        ax.set_visible(False)
    fig.colorbar(sc, ax=list(axes[:n]), shrink=0.8, label=LABELS.get(name, name))
    return fig


def flow_profiles(data, times, x_ref, ref, saturation, axis_label: str, title: str):
    """Suction and degree of saturation along a flow column at each time: dots the peridynamic
    points (``data`` of ``profiles.csv``), lines the reference ``ref[t]`` at ``x_ref``."""
    fig, (left, right) = new_figure(ncols=2)
    for k, target in enumerate(times):
        sel = data["time_s"] == target
        left.plot(data["x_m"][sel] * 100, data["suction_Pa"][sel] / 1e3, "o", ms=3, color=f"C{k}")
        left.plot(x_ref * 100, ref[target] / 1e3, "-", lw=1, color=f"C{k}", label=f"t = {target:g} s")
        right.plot(data["x_m"][sel] * 100, data["saturation"][sel], "o", ms=3, color=f"C{k}")
        right.plot(x_ref * 100, saturation(ref[target]), "-", lw=1, color=f"C{k}")
    left.set_xlabel(axis_label)
    left.set_ylabel("suction [kPa]")
    left.legend(fontsize="small", title="dots PD, lines finite volumes", title_fontsize="small")
    left.set_title(title, fontsize="medium")
    right.set_xlabel(axis_label)
    right.set_ylabel("degree of saturation [-]")
    return fig


def desiccation_damage(positions: np.ndarray, frames, title: str):
    """The damage of a drying layer at each output time, one panel above the other
    (``frames`` of :class:`poromech.peridynamics.desiccation.DryingRecord`)."""
    n = len(frames)
    extent = np.ptp(positions, axis=0)
    width = 7.0
    fig, axes = new_figure(width=width, height=max(width * extent[1] / extent[0], 0.6) + 0.5, nrows=n)
    axes = np.atleast_1d(axes).ravel()
    dx = float(np.min(np.diff(np.unique(positions[:, 0]))))
    size = (72.0 * width * 0.8 * dx / extent[0]) ** 2
    for ax, (t, damage, *_rest) in zip(axes, frames):
        shown = ax.scatter(positions[:, 0] * 100, positions[:, 1] * 100, c=damage, s=size, marker="s", cmap="magma_r",
                           vmin=0.0, vmax=1.0, linewidths=0)
        ax.set_aspect("equal")
        ax.set_title(f"t = {t:g} s", fontsize="small")
        ax.set_ylabel("y [cm]")
        ax.grid(False)
    axes[0].set_title(f"{title}: damage at t = {frames[0][0]:g} s", fontsize="small")
    axes[-1].set_xlabel("x [cm]")
    fig.colorbar(shown, ax=list(axes), shrink=0.8, label="damage [-]")
    return fig


def desiccation_drying(record, title: str):
    """The layer's mean degree of saturation and the number of cracks that reach its top
    against time (a :class:`poromech.peridynamics.desiccation.DryingRecord`)."""
    fig, ax = new_figure()
    t = np.asarray(record.times)
    ax.semilogx(t, record.mean_saturation, color="C0")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("mean degree of saturation [-]", color="C0")
    cracks = ax.twinx()
    cracks.semilogx(t, record.surface_cracks, drawstyle="steps-post", color="C3")
    cracks.set_ylabel("cracks reaching the top [-]", color="C3")
    first = record.first_crack()
    if first is not None:
        ax.axvline(t[first], color="0.5", lw=0.8, ls="--")
    ax.set_title(title, fontsize="medium")
    return fig
