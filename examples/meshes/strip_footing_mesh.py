"""Writes the Gmsh mesh of the strip-footing example (``poromech/examples/data/strip-footing.msh``):
the half section of a plane-strain half-space under a rigid strip footing, with its physical
groups named as Gmsh would name them.

Ground: x in [0, 3] m (x = 0 is the footing's centre line), y in [-2, 0] m; footing: x in
[0, 0.5] m (half-width b = 0.5 m), y in [0, 0.25] m. Quadrilaterals of 0.125 m; physical
surfaces ``ground`` and ``footing``, physical lines ``base`` (y = -2), ``far`` (x = 3),
``centre`` (x = 0) and ``surface`` (y = 0, beside the footing). The same mesh can be drawn in
Gmsh itself and saved as version 2.2; poromech reads either through meshio.

    python examples/meshes/strip_footing_mesh.py
"""

from pathlib import Path

import meshio
import numpy as np

SIZE = 0.125
WIDTH, DEPTH, HALF_WIDTH, FOOTING = 3.0, 2.0, 0.5, 0.25


def main(path: Path) -> None:
    xs = np.linspace(0.0, WIDTH, int(round(WIDTH / SIZE)) + 1)
    ys = np.linspace(-DEPTH, FOOTING, int(round((DEPTH + FOOTING) / SIZE)) + 1)
    index = {}
    points = []
    for j, y in enumerate(ys):
        for i, x in enumerate(xs):
            if y > 1e-12 and x > HALF_WIDTH + 1e-12:
                continue  # above the ground, beside the footing: no node
            index[i, j] = len(points)
            points.append((x, y, 0.0))
    quads, quad_tags = [], []
    for j in range(len(ys) - 1):
        for i in range(len(xs) - 1):
            corners = [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)]
            if all(c in index for c in corners) and not (ys[j] >= -1e-12 and xs[i + 1] > HALF_WIDTH + 1e-12):
                quads.append([index[c] for c in corners])
                quad_tags.append(2 if ys[j] >= -1e-12 else 1)
    lines, line_tags = [], []

    def edge(nodes, tag):
        for a, b in zip(nodes[:-1], nodes[1:]):
            lines.append([a, b])
            line_tags.append(tag)

    j0 = int(np.argmin(np.abs(ys)))
    edge([index[i, 0] for i in range(len(xs))], 3)  # base
    edge([index[len(xs) - 1, j] for j in range(j0 + 1)], 4)  # far
    edge([index[0, j] for j in range(j0 + 1)], 5)  # centre line under the footing
    edge([index[i, j0] for i in range(len(xs)) if xs[i] >= HALF_WIDTH - 1e-12], 6)  # free surface
    mesh = meshio.Mesh(
        np.array(points), [("quad", np.array(quads)), ("line", np.array(lines))],
        cell_data={"gmsh:physical": [np.array(quad_tags), np.array(line_tags)],
                   "gmsh:geometrical": [np.array(quad_tags), np.array(line_tags)]},
        field_data={"ground": np.array([1, 2]), "footing": np.array([2, 2]), "base": np.array([3, 1]),
                    "far": np.array([4, 1]), "centre": np.array([5, 1]), "surface": np.array([6, 1])})
    meshio.write(path, mesh, file_format="gmsh22", binary=False)
    print(f"wrote {path}: {len(points)} nodes, {len(quads)} quadrilaterals")


if __name__ == "__main__":
    main(Path(__file__).resolve().parents[2] / "poromech" / "examples" / "data" / "strip-footing.msh")
