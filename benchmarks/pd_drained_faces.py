"""Coupled PD pressure where it was weakest: fast loads next to drained faces, and drying fronts.

1. The plate-compressed block (``poromech.peridynamics.column.plate_block``: plane strain,
   40 cm x 3 cm, dx = 0.5 cm, horizon 3 dx, smooth plates, free drained sides, water), loaded in
   a first step of 1e-4 a^2/c: the largest rise of the pressure toward a drained face and the
   largest second difference along the width over p0, the middle over p0, then the relative L2
   error against the closed form (Terzaghi across the width) at T = 0.05, 0.2, 1, with the
   drained faces as the flow's anti-mirror ghosts beyond the free faces and, for comparison, as
   the faces' points held at p = 0. Writes ``pd_plate_block.png`` (profiles) to ``--figure-dir``.
2. The consolidation column (``pd-consolidation``) drained at the base and at base and top,
   loaded in its first step from the unloaded, drained state (``load.start = "step"``, the first
   output at that step): the first step's largest second difference of the rows' mean pressure
   and the middle over p0 (from ``isochrones.csv``), and the Terzaghi errors of the run.
3. ``pd-unsaturated-drying`` at dx = 1, 0.5, 0.25 cm with each bond's path-mean conductivity on
   the bond-based operator against the arithmetic pair mean blended with the correspondence
   operator (the old default): relative L2 error of the suction change at 50/200/1000 s.

    python benchmarks/pd_drained_faces.py [--figure-dir DIR]     (about 2 minutes on 2 cores)
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np

from poromech.cli import main
from poromech.io.results import read_csv
from poromech.materials import elastic_law
from poromech.materials.elastic import moduli_from_young
from poromech.peridynamics.column import plate_block
from poromech.peridynamics.poroelastic import PoroelasticSolver
from poromech.porous_media.consolidation import plate_compression_consolidation
from poromech.reference.terzaghi import Terzaghi

FACTORS = (1e-4, 0.05, 0.2, 1.0)


def centre_line(positions, mask, axis):
    across = positions[:, 1 - axis]
    lines = np.unique(across[mask])
    on = np.nonzero(mask & np.isclose(across, lines[len(lines) // 2]))[0]
    return on[np.argsort(positions[on, axis])]


def block_run(faces: str):
    start = time.perf_counter()
    half_width, strain, conductivity, storage, spacing = 0.2, 1e-3, 1e-9, 0.4 / 2.2e9, 0.005
    law = elastic_law(young_modulus=10e6, poisson_ratio=0.3)
    bulk, shear = moduli_from_young(10e6, 0.3)
    modulus = bulk + 4.0 * shear / 3.0
    block = plate_block(half_width=half_width, height=0.03, spacing=spacing, law=law, strain=strain,
                        conductivity=conductivity, storage=storage, drained_faces=faces)
    solver = PoroelasticSolver(block.problem, block.flow, np.zeros((block.problem.model.size, 0)))
    c, p0 = plate_compression_consolidation(conductivity, storage, 1.0, shear, modulus, strain)
    drained = half_width if faces == "ghosts" else half_width - 0.5 * spacing  # held points: the plane through them
    exact = Terzaghi(2.0 * drained, c, modulus, p0, drainage="two-sided")
    t_c = drained**2 / c
    positions = block.flow.model.cloud.positions
    free = block.flow_inside & ~block.flow.fixed
    line = centre_line(positions, block.flow_inside, axis=0)
    u, p, t, dt = np.zeros((block.problem.model.size, 2)), np.zeros(block.flow.model.size), 0.0, 1e-4 * t_c
    rows, profiles = [], {}
    for factor in FACTORS:
        while t < factor * t_c * (1 - 1e-12):
            size = min(dt, factor * t_c - t)
            step = solver.step(u, p, size, 1.0)
            u, p, t, dt = step.u, step.p, t + size, min(1.05 * dt, 0.002 * t_c)
        profile = p[line] / p0
        reference_values = exact.pore_pressure(np.clip(positions[free, 0] + drained, 0.0, 2.0 * drained), t)
        error = np.linalg.norm(p[free] - reference_values) / np.linalg.norm(reference_values)
        rows.append((factor, error, np.max(np.diff(profile[len(profile) // 2:])), np.max(np.abs(np.diff(profile, 2))),
                     profile[len(profile) // 2]))
        profiles[factor] = (positions[line, 0], profile, exact.pore_pressure(np.clip(positions[line, 0] + drained, 0.0, 2.0 * drained), t) / p0)
    return rows, profiles, time.perf_counter() - start


def block_study(figure_dir: Path | None) -> None:
    print("1. plate-compressed block, 40 x 3 cm, dx = 0.5 cm, water")
    print("   drained faces | T      | rel L2 error | rise toward face / p0 | max |d2 p| / p0 | middle / p0")
    results = {}
    for faces in ("ghosts", "held"):
        rows, profiles, wall = block_run(faces)
        results[faces] = profiles
        for factor, error, rise, second, middle in rows:
            print(f"   {faces:13s} | {factor:<6g} | {100 * error:10.2f} % | {rise:21.3f} | {second:15.3f} | {middle:.4f}")
        print(f"   {faces:13s} | wall {wall:.1f} s")
    if figure_dir is not None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
        for ax, factors, title in ((axes[0], FACTORS[:1], "first step (T = 1e-4)"), (axes[1], FACTORS[1:], "T = 0.05, 0.2, 1")):
            for factor in factors:
                x, ghost, exact = results["ghosts"][factor]
                xh, held, _ = results["held"][factor]
                ax.plot(100 * x, exact, "k-", lw=1)
                ax.plot(100 * x, ghost, "o", ms=3, color="tab:blue", label="ghosts beyond the faces" if factor == factors[0] else None)
                ax.plot(100 * xh, held, "s", ms=3, mfc="none", color="tab:red", label="face points held" if factor == factors[0] else None)
            ax.set_title(title)
            ax.set_xlabel("x [cm]")
            ax.grid(alpha=0.3)
        axes[0].set_ylabel("p / p0 [-]")
        axes[0].legend(title="lines: closed form")
        fig.suptitle("Plate-compressed block, drained free sides: PD pore pressure across the width")
        fig.tight_layout()
        figure_dir.mkdir(parents=True, exist_ok=True)
        fig.savefig(figure_dir / "pd_plate_block.png", dpi=120)
        print(f"   figure: {figure_dir / 'pd_plate_block.png'}")


def column_study(root: Path) -> None:
    print("2. consolidation column, loaded in its first step (1e-4 H^2/c_v) from the unloaded, drained state")
    print("   drainage      | first step: max |d2 p| / p0, middle / p0 | Terzaghi rel L2 at T_v = 0.05 / 0.1 / 0.2 / 0.5 / 1")
    for drainage in ("base", "base-and-top"):
        out = root / drainage
        assert main(["run", "pd-consolidation", "--out", str(out), "--quiet", "--set", "load.start='step'",
                     "--set", f"column.drainage={drainage!r}", "--set", "time_factors=[1e-4, 0.05, 0.1, 0.2, 0.5, 1.0]"]) == 0
        summary = json.loads((out / "summary.json").read_text())
        iso = read_csv(out / "isochrones.csv")
        first = iso["time_factor"] == iso["time_factor"].min()  # the first output is the first step
        heights = np.unique(iso["y_m"][first])
        row_mean = np.array([np.mean(iso["pore_pressure_Pa"][first & (iso["y_m"] == h)]) for h in heights])
        profile = row_mean / summary["initial_pore_pressure_Pa"]
        errors = " / ".join(f"{100 * summary[f'relative_l2_error_Tv={tv:g}']:.2f}" for tv in (0.05, 0.1, 0.2, 0.5, 1.0))
        print(f"   {drainage:13s} | {np.max(np.abs(np.diff(profile, 2))):.3f}, {profile[len(profile) // 2]:.4f} | {errors} %")


def drying_study(root: Path) -> None:
    print("3. pd-unsaturated-drying: relative L2 error of the suction change at 50 / 200 / 1000 s")
    for label, overrides in (("path mean, bond-based (default)", []),
                             ("arithmetic, blend f = 0.3 (old)", ["numerics.conductivity_mean='arithmetic'", "numerics.bond_fraction=0.3"])):
        for spacing in (0.01, 0.005, 0.0025):
            out = root / f"dry-{len(overrides)}-{spacing}"
            start = time.perf_counter()
            args = ["run", "pd-unsaturated-drying", "--out", str(out), "--quiet", "--set", f"column.spacing={spacing}"]
            for item in overrides:
                args += ["--set", item]
            assert main(args) == 0
            summary = json.loads((out / "summary.json").read_text())
            errors = " / ".join(f"{100 * summary[f'relative_l2_error_t={t}']:.2f}" for t in (50, 200, 1000))
            print(f"   {label:32s} dx = {100 * spacing:4.2f} cm: {errors} %  ({time.perf_counter() - start:.1f} s)")


def main_() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--figure-dir", type=Path, default=None, help="where to write pd_plate_block.png")
    args = parser.parse_args()
    block_study(args.figure_dir)
    with tempfile.TemporaryDirectory() as tmp:
        column_study(Path(tmp))
        drying_study(Path(tmp))


if __name__ == "__main__":
    main_()
