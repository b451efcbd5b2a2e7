"""Tutorial: fitting c_v and E to your own consolidation data.

Reads a CSV of measured time series (time, pore pressure at a sensor, settlement), fits
Terzaghi's solution to it (c_v from the pore pressure and the settlement's time scale, the
constrained modulus E from the settlement's magnitude), prints the estimates with their standard
errors and draws the data beside the fitted curves. The default data file is the one shipped with
the ``consolidation-fit`` example (synthetic, seed 002's column with 2 % noise: c_v = 3.04e-4 m^2/s,
E = 3.49 MPa); point it at yours with ``--data`` and give your column.

    python examples/tutorials/fit_consolidation_data.py [OUT_DIR] [--data FILE.csv] [--height H]
        [--stress Q] [--sensor-height Y]

Units SI: time [s], pore pressure [Pa, compression positive], settlement [m, positive downward].
"""

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from poromech.calibration.consolidation import fit_consolidation  # noqa: E402
from poromech.io.results import read_csv  # noqa: E402
from poromech.scenarios.loader import EXAMPLES_DIR  # noqa: E402

parser = argparse.ArgumentParser()
parser.add_argument("out", nargs="?", default="results/tutorial-fit")
parser.add_argument("--data", type=Path, default=EXAMPLES_DIR / "data" / "consolidation_synthetic.csv")
parser.add_argument("--height", type=float, default=0.06, help="column height, drained at its base [m]")
parser.add_argument("--stress", type=float, default=2e4, help="applied total stress, compression positive [Pa]")
parser.add_argument("--sensor-height", type=float, default=0.06, help="pore-pressure sensor above the drained face [m]")
args = parser.parse_args()
out = Path(args.out)
(out / "figures").mkdir(parents=True, exist_ok=True)

# 1. The data: any CSV with these columns (read_csv refuses a malformed file with a clear message).
data = read_csv(args.data, required=["time_s", "pore_pressure_Pa", "settlement_m"])

# 2. The fit: nonlinear least squares on Terzaghi's series, both signals at once.
fit = fit_consolidation(args.height, args.stress, data["time_s"], pore_pressure=data["pore_pressure_Pa"],
                        sensor_height=args.sensor_height, settlement=data["settlement_m"])
print(f"c_v = {fit.consolidation_coefficient:.4g} ± {fit.consolidation_coefficient_std:.2g} m^2/s, "
      f"E = {fit.constrained_modulus / 1e6:.4g} ± {fit.constrained_modulus_std / 1e6:.2g} MPa "
      f"({fit.points} values fitted; residual RMS {fit.pore_pressure_rms:.3g} Pa, {fit.settlement_rms:.3g} m)")

# 3. Data against the fitted solution.
t = np.geomspace(max(data["time_s"].min(), 1e-6), data["time_s"].max(), 200)
fig, (left, right) = plt.subplots(1, 2, figsize=(9, 4))
left.semilogx(data["time_s"], data["pore_pressure_Pa"] / 1e3, "o", ms=3, label="data")
fitted = np.array([fit.solution.pore_pressure(args.sensor_height, time)[0] for time in t])  # one time per call
left.semilogx(t, fitted / 1e3, "k-", label="fitted Terzaghi")
left.set(xlabel="time [s]", ylabel="pore pressure at the sensor [kPa]")
right.semilogx(data["time_s"], data["settlement_m"] * 1e3, "o", ms=3, label="data")
right.semilogx(t, fit.solution.settlement(t) * 1e3, "k-", label="fitted Terzaghi")
right.set(xlabel="time [s]", ylabel="settlement [mm]")
for ax in (left, right):
    ax.grid(alpha=0.3)
    ax.legend()
fig.suptitle(f"fitted c_v = {fit.consolidation_coefficient:.3g} m²/s, E = {fit.constrained_modulus / 1e6:.3g} MPa")
fig.tight_layout()
fig.savefig(out / "figures" / "consolidation_fit.png", dpi=120)
plt.close(fig)
