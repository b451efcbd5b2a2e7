"""A 2-D packing of rods compressed oedometrically by DEM, and Terzaghi's effective stress from
its contact forces, sigma' = (1/V) sum sym(f x l) (seed 002 Eq. 16), against the wall stress,
from Python (the `dem-oedometer` scenario kind adds frames, fabric and force statistics)."""

import numpy as np

from poromech.granular import DEM2D, ContactLaw, effective_stress, expand_radii, polydisperse_packing
from poromech.stepping import ExplicitChunks, RecordCurve, WholeSteps, integrate

law = ContactLaw(normal_stiffness=2e4, tangential_stiffness=9e3, friction=0.6, damping=0.7)
packing, radii = polydisperse_packing((6, 35), (0.020, 0.007), solid_fraction=0.8, length=0.0254, density=1250.0, seed=1)
sim = expand_radii(DEM2D, packing, radii, law)  # grow the discs into a packing, then settle it
sim.relax(1e-5, 200_000)
height0, wall_speed = packing.walls[3] - packing.walls[2], np.array([0.0, 0.0, 0.0, -0.02])  # top wall 2 cm/s down


def advance(n):
    for _ in range(n):
        sim.step(wall_speed)
    return n, None


curve = RecordCurve("curve", lambda run: {"axial_strain": 1.0 - (packing.walls[3] - packing.walls[2]) / height0,
                                          "wall_stress_Pa": -sim.wall_stress()[1],
                                          "contact_stress_Pa": -effective_stress(sim.contacts(), sim.volume, True)[1, 1]})
integrate(ExplicitChunks(advance, lambda state: 250, stops=8), WholeSteps(), [curve])
sim.relax(1e-5, 200_000)
wall, contact = -sim.wall_stress()[1], -effective_stress(sim.contacts(), sim.volume, True)[1, 1]
print(f"{curve.table()['axial_strain'][-1]:.2%} axial strain: wall stress {wall / 1e3:.2f} kPa, "
      f"contact-force stress {contact / 1e3:.2f} kPa (difference {abs(contact - wall) / wall:.1e})")
