"""The implicit DEM-fluid coupling of ``dem-consolidation`` (seed 002 Fig. 4, 220 rods, water):

1. the fluid step: the example with 1, 2, 5 and 10 DEM steps per fluid step, the wall time and
   how far the bottom pore pressure, the settlement and the fitted c_v move from the 1-step run;
2. undrained loading (k = 1e-16 m^2): the bottom pore pressure 3000 DEM steps (0.07 s) after the
   load is on, over the stress added to the packing's own, against Skempton's
   B = 1 / (1 + n E_oed / K_f) with the packing's drained secant constrained modulus to the
   applied stress, for water, softer fluids and an incompressible one, with the skeleton modulus
   the measured B implies (for the softer fluids the skeleton is loaded to a fraction of the
   stress, where its secant modulus differs).

Run: ``.venv/bin/python benchmarks/dem_fluid.py`` (about 2 minutes on 2 cores).
"""

from __future__ import annotations

import json
import math
import tempfile
import time
from pathlib import Path

import numpy as np

from poromech.cli import main
from poromech.granular.dem_fluid import drained_constrained_modulus
from poromech.io.results import read_csv
from poromech.scenarios import loader
from poromech.scenarios.dem_consolidation import consolidating_column

FLUID_STEPS = (1, 2, 5, 10)
FLUID_MODULI = (2.2e9, 2e7, 2e6, 5e5, math.inf)


def fluid_step_study(root: Path) -> None:
    print("DEM steps per fluid step | wall [s] | rms / max |dp_bottom| / sigma | settlement at 1 s | c_v fit [m2/s] | vs 1 step")
    reference = None
    for steps in FLUID_STEPS:
        out = root / f"m{steps}"
        start = time.perf_counter()
        main(["run", "dem-consolidation", "--out", str(out), "--quiet", "--set", f"fluid.update_every={steps}"])
        wall = time.perf_counter() - start
        rows = read_csv(out / "consolidation.csv")
        cv = json.loads((out / "summary.json").read_text())["consolidation_coefficient_m2_per_s"]
        if reference is None:
            reference = rows, cv
        dp = np.abs(rows["pore_pressure_bottom_Pa"] - reference[0]["pore_pressure_bottom_Pa"]) / 2e4
        print(f"{steps:24d} | {wall:8.1f} | {np.sqrt(np.mean(dp**2)):.4f} / {dp.max():.4f} | {rows['settlement_m'][-1] * 1e3:14.3f} mm | {cv:14.5f} | "
              f"{cv / reference[1] - 1:+.4f}")


def undrained_study() -> None:
    scenario = loader.load("dem-consolidation", ["fluid.permeability=1e-16"]).model
    print("\nK_f [Pa] | n | E_oed drained [Pa] | B closed form | p_bottom / stress added after 3000 steps | error | "
          "skeleton modulus it implies [Pa]")
    for modulus in FLUID_MODULI:
        fluid = scenario.fluid.model_copy(update={"bulk_modulus": modulus})
        packing, sim, column, servo = consolidating_column(scenario.packing, scenario.contact, fluid, scenario.load.stress,
                                                           scenario.load.servo_gain, None, scenario.load.local_damping)
        area = (packing.walls[1] - packing.walls[0]) * packing.length
        before = sim.wall_force[3] / area  # the packing's own stress, carried by the skeleton
        drained = drained_constrained_modulus(servo, 1000, scenario.contact.damping)
        porosity = 1.0 - packing.solid_fraction
        closed = 1.0 / (1.0 + porosity * drained / modulus)
        servo.advance(3000)
        ratio = column.pressure[0] / (sim.wall_force[3] / area - before)
        implied = (1.0 / ratio - 1.0) * modulus / porosity if ratio < 1.0 else math.inf
        print(f"{modulus:8.3g} | {porosity:.3f} | {drained:18.4g} | {closed:13.5f} | {ratio:40.5f} | {ratio / closed - 1:+.4f} | "
              f"{implied:.4g}")


if __name__ == "__main__":
    with tempfile.TemporaryDirectory() as root:
        fluid_step_study(Path(root))
    undrained_study()
