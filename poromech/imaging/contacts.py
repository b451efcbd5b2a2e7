"""The contact network of an imaged packing: which grains touch, where, and which touch the walls.

The reference outlines are carried to each image by each grain's affine map from the image
correlation. Two grains are in contact when their outlines come within ``tolerance`` of each
other (a segmented outline is uncertain by about a pixel, and touching grains show no gap); the
contact point is the midpoint of the closest pair of outline points. The walls are the four sides
of the box the packing fills: in each image a side lies at the grains' extreme along it, and a
grain whose outline comes within ``wall_tolerance`` of that side touches it there (wider than
between grains: rods pressed into a compliant wall, or a wall not quite straight, end short of
the extreme by more than a pixel). The contact list
has the format of :mod:`poromech.granular.contact_stress` (a wall contact has particle_b = -1 and
its contact point as centroid_b), with zero forces: GEM supplies them.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from ..granular.contact_stress import Contacts
from .dic import GrainMotions
from .segmentation import Grains

WALL_SIDES = ("left", "right", "bottom", "top")


def current_outlines(grains: Grains, motions: GrainMotions) -> tuple[list[np.ndarray], np.ndarray]:
    """Each grain's outline and centroid in the image the motions belong to [m]."""
    centroids = grains.centroids + motions.displacement
    outlines = [c + (o - x0) @ f.T for o, x0, c, f in
                zip(grains.outlines, grains.centroids, centroids, motions.deformation_gradient)]
    return outlines, centroids


def contact_network(grains: Grains, motions: GrainMotions, tolerance: float, walls: tuple[str, ...] = WALL_SIDES,
                    wall_tolerance: float | None = None) -> tuple[Contacts, np.ndarray]:
    """The contacts of one image and its wall box (x_left, x_right, y_bottom, y_top) [m]."""
    outlines, centroids = current_outlines(grains, motions)
    reach = np.array([np.max(np.linalg.norm(o - c, axis=1)) for o, c in zip(outlines, centroids)])
    trees = [cKDTree(o) for o in outlines]
    a, b, points = [], [], []
    for i, j in sorted(cKDTree(centroids).query_pairs(2 * reach.max() + tolerance)):
        if np.linalg.norm(centroids[i] - centroids[j]) > reach[i] + reach[j] + tolerance:
            continue
        distance, nearest = trees[j].query(outlines[i], distance_upper_bound=tolerance)
        if not np.isfinite(distance).any():
            continue
        k = int(np.argmin(distance))
        a.append(i)
        b.append(j)
        points.append(0.5 * (outlines[i][k] + outlines[j][nearest[k]]))
    every = np.concatenate(outlines)
    box = np.array([every[:, 0].min(), every[:, 0].max(), every[:, 1].min(), every[:, 1].max()])
    wall_tolerance = tolerance if wall_tolerance is None else wall_tolerance
    wall_points = []
    for side in walls:
        index = WALL_SIDES.index(side)
        axis, high = index // 2, index % 2 == 1
        for g, o in enumerate(outlines):
            extreme = int(np.argmax(o[:, axis]) if high else np.argmin(o[:, axis]))
            if abs(o[extreme, axis] - box[index]) <= wall_tolerance:
                point = o[extreme].copy()
                point[axis] = box[index]
                wall_points.append((g, point))
    pa = np.array(a + [g for g, _ in wall_points], dtype=np.int64)
    pb = np.array(b + [-1] * len(wall_points), dtype=np.int64)
    point = np.array(points + [p for _, p in wall_points]).reshape(-1, 2)
    cb = np.where(pb[:, None] >= 0, centroids[np.maximum(pb, 0)], point)
    return Contacts(pa, pb, centroids[pa], cb, point, np.zeros_like(point)), box
