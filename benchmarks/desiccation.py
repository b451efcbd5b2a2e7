"""Desiccation cracking against layer thickness (:mod:`poromech.peridynamics.desiccation`): the
example's clay layer (E = 10 MPa, nu = 0.3, G_c = 0.1 J/m^2, van Genuchten s_a = 100 kPa,
k = 1e-15 m^2, evaporation 1e-7 m/s, dx = 1 mm, delta = 3 mm), eight thicknesses long, dried
until its mean degree of saturation has fallen by about 0.2. Prints per thickness the time,
mean suction, degree of saturation and volumetric water content at the first crack, the
cracks that reach the top at the end, their spacing (length / count) and its ratio to the
thickness, and the wall time. Laboratory layers crack at a spacing that grows about linearly
with their thickness (Nahlawi & Kodikara 2006, Geotech. Geol. Eng. 24, 1641).

    python benchmarks/desiccation.py [--thicknesses 0.006 0.01 0.015] [--aspect 8]
"""

from __future__ import annotations

import argparse
import time


from poromech.peridynamics.desiccation import dry, drying_layer
from poromech.porous_media.retention import VanGenuchtenSoil
from poromech.studies import one_blas_thread

EVAPORATION = 1e-7  # [m/s]


def crack_row(thickness: float, aspect: float, spacing: float) -> str:
    soil = VanGenuchtenSoil(100e3, 2.0, 0.5, 0.45, 1e-15)
    length = round(aspect * thickness / spacing) * spacing
    layer = drying_layer(length, thickness, spacing, soil, EVAPORATION, 10e6, 0.3, 0.1)
    end = 0.2 * soil.porosity * thickness / EVAPORATION
    tic = time.perf_counter()
    record = dry(layer, [end / 4, end / 2, end], time_step_max=200.0)
    wall = time.perf_counter() - tic
    first = record.first_crack()
    count = record.surface_cracks[-1]
    at_first = ("   (no crack)" if first is None else
                f"{record.times[first]:8.0f} {record.mean_suction[first] / 1e3:8.1f} {record.mean_saturation[first]:7.3f} "
                f"{record.water_content[first]:7.3f}")
    spacing_m = length / count if count else float("nan")
    return (f"{thickness * 1e3:6.1f} {length * 1e3:6.0f} {layer.problem.model.size:6d} {at_first}   {count:3d} "
            f"{spacing_m * 1e3:8.1f} {spacing_m / thickness:6.2f} {wall:7.1f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--thicknesses", type=float, nargs="+", default=[0.006, 0.01, 0.015], help="layer thicknesses [m]")
    parser.add_argument("--aspect", type=float, default=8.0, help="length / thickness [-]")
    parser.add_argument("--spacing", type=float, default=0.001, help="grid spacing [m]")
    args = parser.parse_args()
    print("H[mm]  L[mm] points | first crack: t[s] s[kPa]   S_r   theta | cracks spacing[mm] /H  wall[s]")
    for thickness in args.thicknesses:
        print(crack_row(thickness, args.aspect, args.spacing), flush=True)


if __name__ == "__main__":
    with one_blas_thread():
        main()
