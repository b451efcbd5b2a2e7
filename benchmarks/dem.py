"""DEM contact loop throughput: contact-steps per second per core on a 3-D packing of 4,096
spheres under oedometric load, against YADE on the same packing where YADE is installed.

The packing: spheres on a 16^3 simple cubic lattice with radii in [0.96, 1] x 5 mm, lattice
spacing 0.95 x 10 mm (every lattice neighbour overlaps), jittered by 0.05 mm; linear contact law
k_n = 1e5 N/m, k_s = 5e4 N/m, mu = 0.6, local damping 0.7, six frictionless walls, the top one
compressing the packing by 2 % over 2,000 steps. poromech runs serially (one core); YADE
(Debian package ``yade``) runs with ``-j1`` the same steps with Young's modulus and Poisson's ratio
chosen so that its FrictPhys stiffnesses are the same k_n and k_s (k_n = E r for equal radii,
k_s = nu k_n). Only the stepping is timed, and only sphere-sphere contacts are counted.

    python benchmarks/dem.py [--steps 2000]
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from poromech.granular.dem import DEM3D, ContactLaw, lattice_sphere_packing

KN, KS, MU, RADIUS, DENSITY = 1e5, 5e4, 0.6, 0.005, 2650.0

YADE_SCRIPT = """
import time, math
import numpy as np
data = np.loadtxt('packing.txt'); walls = np.loadtxt('walls.txt')
mat = O.materials.append(FrictMat(young={young}, poisson={poisson}, frictionAngle=math.atan({mu}), density={density}))
for x, y, z, r in data:
    O.bodies.append(sphere((x, y, z), r, material=mat))
ids = []
for axis, pos, sense in ((0, walls[0], 1), (0, walls[1], -1), (1, walls[2], 1), (1, walls[3], -1), (2, walls[4], 1), (2, walls[5], -1)):
    ids.append(O.bodies.append(wall(pos, axis=axis, sense=sense, material=mat)))
O.engines = [
    ForceResetter(),
    InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Wall_Aabb()]),
    InteractionLoop([Ig2_Sphere_Sphere_ScGeom(), Ig2_Wall_Sphere_ScGeom()], [Ip2_FrictMat_FrictMat_FrictPhys()],
                    [Law2_ScGeom_FrictPhys_CundallStrack()]),
    NewtonIntegrator(damping=0.7),
]
O.dt = {dt}
steps = {steps}
O.bodies[ids[5]].state.vel = (0, 0, -0.02 * (walls[5] - walls[4]) / (steps * O.dt))
O.run(10, True)
count, elapsed = 0, 0.0
for k in range(steps // 100):
    t = time.time()
    O.run(100, True)
    elapsed += time.time() - t
    count += 100 * sum(1 for i in O.interactions if i.isReal and i.id1 < {n} and i.id2 < {n})
print("YADE_RESULT", count, elapsed)
"""


def packing():
    x, r, walls = lattice_sphere_packing(16, RADIUS, 0.04, 0.05, seed=0)
    x = x + np.random.default_rng(1).normal(0.0, 5e-5, x.shape)
    return x, r, walls


def run_poromech(steps: int):
    x, r, walls = packing()
    sim = DEM3D(x, r, walls, DENSITY, ContactLaw(KN, KS, MU, 0.7))
    for _ in range(10):  # compile and settle the first contacts
        sim.step()
    speed = 0.02 * (walls[5] - walls[4]) / (steps * sim.dt)
    sim.contact_steps = 0
    tic = time.perf_counter()
    for _ in range(steps):
        sim.step(np.array([0.0, 0.0, 0.0, 0.0, 0.0, -speed]))
    wall = time.perf_counter() - tic
    return sim.contact_steps, wall, sim.dt, len(r)


def run_yade(steps: int, dt: float, n: int):
    exe = shutil.which("yade")
    if exe is None:
        return None
    x, r, walls = packing()
    with tempfile.TemporaryDirectory() as tmp:
        np.savetxt(Path(tmp) / "packing.txt", np.column_stack([x, r]))
        np.savetxt(Path(tmp) / "walls.txt", walls)
        script = Path(tmp) / "bench.py"
        # FrictPhys: k_n = 2 E r1 r2 / (r1 + r2) = E r for equal radii; k_s = nu k_n
        script.write_text(YADE_SCRIPT.format(young=KN / RADIUS, poisson=KS / KN, mu=MU, density=DENSITY, dt=dt, steps=steps, n=n))
        out = subprocess.run([exe, "-j1", "-n", "-x", str(script)], capture_output=True, text=True, cwd=tmp, timeout=1800)
    found = re.search(r"YADE_RESULT (\d+) ([0-9.eE+-]+)", out.stdout)
    if not found:
        print("YADE did not report:", out.stdout[-400:], out.stderr[-400:])
        return None
    return int(found.group(1)), float(found.group(2))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000)
    args = parser.parse_args()
    contacts, wall, dt, n = run_poromech(args.steps)
    ours = contacts / wall
    print(f"{n:,} spheres, {contacts / args.steps:,.0f} contacts per step on average, {args.steps} steps")
    print(f"poromech DEM3D (serial): {ours / 1e6:6.2f} M contact-steps/s ({wall:.2f} s)")
    yade = run_yade(args.steps, dt, n)
    if yade is None:
        print("YADE not found: install Debian's 'yade' package for the peer comparison")
        return
    theirs = yade[0] / yade[1]
    print(f"YADE -j1:                {theirs / 1e6:6.2f} M contact-steps/s ({yade[1]:.2f} s); poromech / YADE = {ours / theirs:.2f}x")


if __name__ == "__main__":
    main()
