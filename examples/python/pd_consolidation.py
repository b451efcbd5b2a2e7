"""Terzaghi consolidation of a saturated column by coupled peridynamic flow and deformation,
from Python (the `pd-consolidation` scenario kind adds the reference solution and the output)."""

from poromech.materials import elastic_law
from poromech.peridynamics import CoupledTimeStepping, PoroelasticSolver, consolidation_column
from poromech.stepping import RecordCurve, TimeStepControl, integrate

height = 0.2  # [m], drained at its base
column = consolidation_column(height=height, width=0.04, spacing=0.01, law=elastic_law(young_modulus=2e6, poisson_ratio=0.3),
                              load_stress=10e3, conductivity=1e-12 / 1e-3, storage=0.4 / 2.2e9)
cv, p0 = column.consolidation()  # [m^2/s], [Pa]
solver = PoroelasticSolver(column.problem, column.flow)  # monolithic backward Euler
t_c = height**2 / cv  # T_v = c_v t / H^2
stepping = CoupledTimeStepping(solver, [0.1 * t_c, 0.5 * t_c, 1.0 * t_c],
                               start=lambda: solver.equilibrium(column.column_pressure(p0), 1.0))
curve = RecordCurve("settlement", lambda run: {"time_s": run.state.t, "settlement_m": column.settlement(run.state.u)})
integrate(stepping, TimeStepControl("geometric", 1e-4 * t_c, 0.01 * t_c, 1.1), [curve])

table = curve.table()
print(f"c_v = {cv:.3g} m^2/s, undrained excess {p0 / 1e3:.2f} kPa; settlement {table['settlement_m'][-1] * 1e3:.3f} mm "
      f"at T_v = 1 (final {column.load_stress * height / column.modulus * 1e3:.3f} mm)")
