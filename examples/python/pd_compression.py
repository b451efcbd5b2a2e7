"""Plane-strain compression of a Drucker-Prager specimen by correspondence peridynamics, from
Python (the `pd-compression` scenario kind does the same from a TOML file, with more output)."""

from poromech.materials import drucker_prager_law
from poromech.peridynamics import QuasiStaticLoading, QuasiStaticSolver, compression_specimen
from poromech.stepping import CutOnFailure, RecordCurve, integrate

law = drucker_prager_law(young_modulus=20e6, poisson_ratio=0.3, friction_angle=30.0, cohesion=10e3)
specimen = compression_specimen(width=0.08, height=0.16, thickness=0.01, spacing=0.01, horizon=0.03, dimension=2,
                                law=law, confining_pressure=50e3, specific_volume=1.8)
solver = QuasiStaticSolver(specimen.problem, tolerance=1e-4)
loading = QuasiStaticLoading(specimen.problem, solver, specimen.state0, final_load=0.03 * specimen.height, steps=10)
row = lambda run: {"axial_strain": run.state.load / specimen.height, "axial_stress_Pa": specimen.platen_stress(run.state.force)}
curve = RecordCurve("curve", row, initial=row)  # a row at the start and after every step
integrate(loading, CutOnFailure(max_cuts=4), [curve])

table = curve.table()
print(f"peak platen stress {table['axial_stress_Pa'].max() / 1e3:.1f} kPa "
      f"at {table['axial_strain'][table['axial_stress_Pa'].argmax()]:.2%} axial strain")
