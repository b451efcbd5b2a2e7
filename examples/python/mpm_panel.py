"""A dry Drucker-Prager panel compressed by a rough rigid plate on a fixed base, by the material
point method, from Python (the `mpm-compression` scenario kind adds the pore fluid, symmetry,
snapshots and output)."""

from poromech.materials import drucker_prager_law
from poromech.mpm import Grid, MPMModel, block_points, explicit_stepping
from poromech.stepping import RecordCurve, WholeSteps, integrate

law = drucker_prager_law(young_modulus=10e6, poisson_ratio=0.3, friction_angle=30.0, cohesion=20e3)
points, volumes = block_points([0.0, 0.0], [0.2, 0.4], 0.02, 2)
model = MPMModel(Grid.covering([0.0, 0.0], [0.2, 0.4], 0.02, padding=3), law, points, volumes, density=2000.0)
model.add_plate(axis=1, position=0.4, velocity=-0.05, side=-1)  # the top plate moves down at 5 cm/s
model.add_plate(axis=1, position=0.0, velocity=0.0, side=+1)  # a fixed base
dt, records = 0.5 * model.critical_time_step(), 20
steps = int(0.01 / 0.05 / dt)  # 1 cm of plate travel
stepping = explicit_stepping(model, dt, lambda state: steps // records, records)
curve = RecordCurve("curve", lambda run: {"travel_m": 0.4 - model.plates[0, 2], "force_N": -run.state.report.reaction[0, 1]})
integrate(stepping, WholeSteps(), [curve])

table = curve.table()
print(f"plate force {table['force_N'].max() / 1e3:.1f} kN/m at most over {table['travel_m'][-1] * 1e3:.1f} mm of travel")
