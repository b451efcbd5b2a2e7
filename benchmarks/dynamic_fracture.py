"""The Kalthoff-Winkler impact (:func:`poromech.peridynamics.fracture_specimens.kalthoff_winkler_plate`):
explicit dynamics with bond damage on the maraging-steel plate struck at 32 m/s between its
two notches, for 90 microseconds. Prints, for each cloud, the angle at which each crack leaves
its notch (the experiment: about 70 degrees), the cracks' lengths, their fastest speed over
10-microsecond windows (against the Rayleigh wave speed, which bounds it), the explicit steps
and the wall time; with ``--figure`` also the damage field at the end.

    python benchmarks/dynamic_fracture.py [--cells 50 100] [--time 90e-6] [--figure kw.png] [--stabilization 1]
                                          [--formulation point|bond-associated]

The 200-cell cloud (80,000 points) takes a few minutes more.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from poromech.peridynamics.fracture_specimens import kalthoff_winkler_plate
from poromech.peridynamics.solvers import ExplicitSolver
from poromech.studies import one_blas_thread


def rayleigh_speed(young_modulus: float, poisson_ratio: float, density: float) -> float:
    """The Rayleigh wave speed [m/s] (Viktorov's approximation, within 0.5 %)."""
    shear_speed = np.sqrt(young_modulus / (2 * (1 + poisson_ratio)) / density)
    return shear_speed * (0.862 + 1.14 * poisson_ratio) / (1 + poisson_ratio)


def impact(cells: int, duration: float, figure: str | None, stabilization: float, formulation: str):
    plate = kalthoff_winkler_plate(cells, stabilization=stabilization, formulation=formulation)
    model = plate.problem.model
    solver = ExplicitSolver(plate.problem, plate.density, damage=plate.damage)
    state = model.material_state(np.zeros((model.size, len(model.law.state_names))))
    u, v = np.zeros((model.size, 2)), np.zeros((model.size, 2))
    v[plate.problem.constrained] = plate.impact_speed
    tic = time.perf_counter()
    intact_step = solver.prepare(state, u)
    history = []  # (t, upper length, lower length)
    t = 0.0
    window = 1e-6
    while t < duration * (1 - 1e-9):
        steps = max(1, int(np.ceil(min(window, duration - t) / solver.time_step)))
        u, v, state, load = solver.run(u, v, state, plate.impact_speed, steps, load0=t * plate.impact_speed)
        t = load / plate.impact_speed
        history.append((t, *plate.crack_lengths()))
    wall = time.perf_counter() - tic
    history = np.array(history)
    span = int(round(10e-6 / window))
    speeds = [(history[span:, k] - history[:-span, k]) / (history[span:, 0] - history[:-span, 0]) for k in (1, 2)]
    upper, lower = plate.crack_angles()
    if figure:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        pos = model.cloud.positions
        fig, ax = plt.subplots(figsize=(3.4, 6))
        shown = ax.scatter(pos[:, 0] * 1e3, pos[:, 1] * 1e3, c=plate.damage.damage(), s=0.4, cmap="viridis", vmin=0, vmax=1)
        ax.set_aspect("equal")
        ax.set_xlabel("x [mm]")
        ax.set_ylabel("y [mm]")
        ax.set_title(f"damage at {t * 1e6:.0f} µs, {cells} points across")
        fig.colorbar(shown, ax=ax, shrink=0.6)
        fig.savefig(figure, dpi=200, bbox_inches="tight")
    return (model.size, model.families.horizon, upper, lower, history[-1, 1], history[-1, 2],
            max(float(np.max(speeds[0], initial=0.0)), float(np.max(speeds[1], initial=0.0))), intact_step, solver.time_step,
            wall)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cells", type=int, nargs="+", default=[50, 100], help="points across the plate's width")
    parser.add_argument("--time", type=float, default=90e-6, help="simulated time [s]")
    parser.add_argument("--figure", help="a PNG of the finest cloud's damage at the end")
    parser.add_argument("--stabilization", type=float, default=1.0, help="the zero-energy penalty G_s")
    parser.add_argument("--formulation", default="point", choices=["point", "bond-associated"],
                        help="the correspondence model (bond-associated: no penalty)")
    args = parser.parse_args()
    c_r = rayleigh_speed(190e9, 0.25, 8000.0)
    penalty = "no penalty" if args.formulation == "bond-associated" else f"G_s = {args.stabilization:g}"
    print(f"Kalthoff-Winkler impact, {args.time * 1e6:.0f} µs, {args.formulation}, {penalty}; the experiment's crack angle is about 70 degrees; "
          f"Rayleigh speed {c_r:.0f} m/s")
    print("cells  points  delta[mm]  angle up/down [deg]  length up/down [mm]  fastest [m/s] (/c_R)  "
          "step first/last [ns]  wall [s]")
    for cells in args.cells:
        figure = args.figure if cells == max(args.cells) else None
        n, delta, up, down, l_up, l_down, fastest, dt0, dt, wall = impact(cells, args.time, figure, args.stabilization,
                                                                        args.formulation)
        print(f"{cells:5d} {n:7,d} {delta * 1e3:9.2f}  {up:8.1f} {down:8.1f}        {l_up * 1e3:7.1f} {l_down * 1e3:7.1f}"
              f"      {fastest:7.0f} ({fastest / c_r:.2f})      {dt0 * 1e9:7.1f} {dt * 1e9:7.1f}       {wall:7.1f}")


if __name__ == "__main__":
    with one_blas_thread():
        main()
