"""Tutorial: a material-point test of your own law parameters.

Modified Cam-Clay with the parameters of your clay, loaded isotropically to a mean effective
stress p'_0 and then sheared in drained triaxial compression at constant cell pressure, through
the single-point driver (the same law kernel the peridynamic and MPM solvers call). Checks the
end of the test against critical-state theory, q/p' = M, and draws q against axial strain and
the stress path in the p'-q plane.

    python examples/tutorials/material_point_own_parameters.py [OUT_DIR] [--steps N]

Units SI; the driver's stresses are positive in tension, p' and q below are reported positive
in compression (p' = -tr(sigma')/3).
"""

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from poromech.drivers.material_point import MaterialPointDriver, drained_triaxial_stage, isotropic_stage  # noqa: E402
from poromech.materials import cam_clay_law  # noqa: E402
from poromech.materials.tensors import mean_stress_and_q  # noqa: E402

parser = argparse.ArgumentParser()
parser.add_argument("out", nargs="?", default="results/tutorial-material-point")
parser.add_argument("--steps", type=int, default=400, help="load steps of the shearing stage")
args = parser.parse_args()
out = Path(args.out)
(out / "figures").mkdir(parents=True, exist_ok=True)

# 1. Your parameters: slope of the critical state line M, compression and swelling indices
#    (lambda, kappa on ln p'), the specific volume at the start, the preconsolidation pressure
#    (negative: compression), and the elasticity (here constant E and nu).
M, lam, kappa = 1.0, 0.11, 0.03
p_c = -150e3  # [Pa]: normally consolidated at p'_0 = 150 kPa
law = cam_clay_law(critical_state_slope=M, compression_index=lam, swelling_index=kappa, initial_specific_volume=2.0,
                   preconsolidation_pressure=p_c, elasticity="linear", young_modulus=5e6, poisson_ratio=0.3)

# 2. The test: start just inside the yield surface, load isotropically to p'_0, then shear to 40 %
#    axial strain at constant lateral stress.
driver = MaterialPointDriver(law)
start = driver.initial_point(np.array([-1e3, -1e3, -1e3, 0.0, 0.0, 0.0]), law.initial_state.copy())
path = driver.run(start, [isotropic_stage(150e3, 50), lambda point: drained_triaxial_stage(point, 0.40, args.steps)],
                  steps=50 + args.steps)

# 3. What came out: p' and q per step (compression positive), the axial strain.
stress = np.array(path.effective_stress)
p, q = mean_stress_and_q(stress)
p = -p  # positive in compression
axial = -np.array(path.strain)[:, 2]
shear = slice(50, None)  # the triaxial stage
ratio = q[-1] / p[-1]
p_cs = 150e3 / (1.0 - M / 3.0)  # the drained path dq/dp' = 3 meets q = M p' there
print(f"end of shearing: p' = {p[-1] / 1e3:.1f} kPa, q = {q[-1] / 1e3:.1f} kPa, q/p' = {ratio:.4f} "
      f"(critical state: M = {M}, at p' = q = {p_cs / 1e3:.1f} kPa)")

fig, (left, right) = plt.subplots(1, 2, figsize=(9, 4))
left.plot(100 * (axial[shear] - axial[50]), q[shear] / 1e3)
left.set(xlabel="axial strain in shearing [%]", ylabel="q [kPa]", title="drained triaxial, NC clay")
pp = np.linspace(0.0, 1.05 * p.max(), 50)
right.plot(p / 1e3, q / 1e3, label="stress path")
right.plot(pp / 1e3, M * pp / 1e3, "k--", label="critical state line q = M p'")
right.set(xlabel="p' [kPa]", ylabel="q [kPa]", title="p'-q plane")
right.legend()
for ax in (left, right):
    ax.grid(alpha=0.3)
fig.tight_layout()
fig.savefig(out / "figures" / "material_point.png", dpi=120)
plt.close(fig)
