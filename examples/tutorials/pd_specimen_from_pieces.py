"""Tutorial: a peridynamic plane-strain compression built from its pieces.

Geometry (a point cloud with platen layers), families (the bonds within the horizon), a law
(Drucker-Prager), the correspondence model, boundary conditions (platens that move), the
quasi-static solver and its load stepping, and the outputs (a load curve, VTU frames for
ParaView, a figure). The ``pd-compression`` scenario kind wires the same pieces from a TOML file;
this script shows them one by one so that you can change any of them.

    python examples/tutorials/pd_specimen_from_pieces.py [OUT_DIR] [--spacing DX]

Units SI; stress positive in tension (the platen stress below is reported positive in compression).
"""

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import meshio  # noqa: E402
import numpy as np  # noqa: E402

from poromech.geometry.cloud import grid_from_counts  # noqa: E402
from poromech.geometry.families import build_families  # noqa: E402
from poromech.io.results import ResultWriter, prepare_directory  # noqa: E402
from poromech.materials import drucker_prager_law  # noqa: E402
from poromech.peridynamics import CorrespondenceModel, Problem, QuasiStaticLoading, QuasiStaticSolver  # noqa: E402
from poromech.stepping import CutOnFailure, RecordCurve, WriteFrames, integrate  # noqa: E402

parser = argparse.ArgumentParser()
parser.add_argument("out", nargs="?", default="results/tutorial-pd-specimen")
parser.add_argument("--spacing", type=float, default=0.005, help="grid spacing [m] (0.01 runs in seconds)")
args = parser.parse_args()

# 1. Geometry: an 8 x 16 cm specimen on a regular grid, and above and below it platen layers two
#    horizons thick (so that the specimen's points next to a platen have complete families).
width, height, dx = 0.08, 0.16, args.spacing
horizon = 3.0 * dx
layers = int(np.ceil(2.0 * horizon / dx))
nx, ny = round(width / dx), round(height / dx)
cloud = grid_from_counts([0.0, -layers * dx], [dx, dx], [nx, ny + 2 * layers], thickness=0.01)  # plane strain, 1 cm thick
x, y = cloud.positions.T
bottom, top = y < 0.0, y > height
inside = ~(bottom | top)

# 2. Families: every point's neighbours within the horizon (a KD-tree), with partial volumes.
families = build_families(cloud, horizon)

# 3. The law (Drucker-Prager, non-associated: no dilatancy; cohesion softening to a residual
#    value) and the correspondence model (its non-affine stabilisation scales with the law's
#    P-wave modulus).
law = drucker_prager_law(young_modulus=20e6, poisson_ratio=0.3, friction_angle=30.0, dilatancy_angle=0.0, cohesion=20e3,
                         softening="linear", softening_modulus=-0.5e6, residual_cohesion=5e3)
model = CorrespondenceModel(cloud, families, law, law.p_wave_modulus, stabilization=0.1)

# 4. Boundary conditions: the bottom platen is fixed, the top one moves down by the load [m];
#    both are rough (x fixed too). Constrained DOFs follow u = base + load * rate.
n = cloud.size
constrained = np.zeros((n, 2), bool)
constrained[bottom | top] = True
rate = np.zeros((n, 2))
rate[top, 1] = -1.0
problem = Problem(model, constrained, np.zeros((n, 2)), rate, np.zeros((n, 2)))

# 5. The solver: adaptive dynamic relaxation per load step; 20 steps to 4 % axial strain, a step
#    that does not converge is halved.
solver = QuasiStaticSolver(problem, tolerance=1e-4)
state0 = np.tile(law.initial_state, (n, 1))
loading = QuasiStaticLoading(problem, solver, state0, final_load=0.04 * height, steps=20, length=height)

# 6. Outputs: the platen stress after every step, a VTU frame every fifth step.
writer = ResultWriter(prepare_directory(Path(args.out), overwrite=True))
plastic = law.state_index("accumulated_plastic_strain")


def row(run):
    force = -problem.reaction(run.state.force, top)[1]  # N (per 1 cm of thickness), compression positive
    return {"axial_strain": run.state.load / height, "platen_stress_Pa": force / (width * cloud.thickness)}


def frame(run):
    writer.field_frame(run.state.load, cloud.positions, [("vertex", np.arange(n)[:, None])],
                       {"displacement_m": run.state.u, "stress_yy_Pa": run.state.stress[:, 1],
                        "plastic_strain": run.state.material[:, plastic], "specimen": inside.astype(float)})


curve = RecordCurve("curve", row, initial=row)
frames = WriteFrames(writer, frame, lambda run: run.state.stop % 5 == 0)
integrate(loading, CutOnFailure(max_cuts=4), [curve, frames])
table = curve.table()
writer.csv("load_curve.csv", table)

# 7. A figure: the load curve, and where the specimen yielded.
fig, (left, right) = plt.subplots(1, 2, figsize=(9, 4), gridspec_kw={"width_ratios": [1.4, 1]})
left.plot(100 * table["axial_strain"], table["platen_stress_Pa"] / 1e3, "o-", ms=3)
left.set(xlabel="axial strain [%]", ylabel="platen stress [kPa] (compression +)", title="load curve")
left.grid(alpha=0.3)
mesh = meshio.read(writer.path("fields/" + writer.frames()[-1][1]))  # the last frame, as ParaView reads it
shown = mesh.point_data["specimen"] > 0
dots = right.scatter(mesh.points[shown, 0] * 100, mesh.points[shown, 1] * 100, c=mesh.point_data["plastic_strain"][shown],
                     s=8, cmap="viridis")
right.set(xlabel="x [cm]", ylabel="y [cm]", title="accumulated plastic strain", aspect="equal")
fig.colorbar(dots, ax=right)
writer.figure("figures/pd_specimen.png", fig)
peak = int(np.argmax(table["platen_stress_Pa"]))
print(f"{n} points, {families.size} bonds; peak {table['platen_stress_Pa'][peak] / 1e3:.1f} kPa at "
      f"{table['axial_strain'][peak]:.2%}; files in {args.out}")
