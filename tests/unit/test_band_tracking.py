"""Band tracking for strong decohesion (poromech.mpm.band_tracking) on a regular arrangement of
points, without a solver: which bifurcated points embed a discontinuity."""

import math

import numpy as np
import pytest

from poromech.materials import drucker_prager as dp
from poromech.mpm import band_tracking as bt

SLOTS = np.array([dp.STATE_NAMES.index("accumulated_plastic_strain"), dp.STATE_NAMES.index("decohesion_active"),
                  dp.STATE_NAMES.index("plastic_strain_at_decohesion"), dp.DISCONTINUITY_SLOT], np.int64)
FIRST = dp.DISCONTINUITY_SLOT


def arrangement(cells=20, points_per_cell=2, cell=0.05):
    """A square of ``cells`` x ``cells`` grid cells filled with ``points_per_cell`` points per axis."""
    d = cell / points_per_cell
    axis = d * (np.arange(cells * points_per_cell) + 0.5)
    x, y = np.meshgrid(axis, axis, indexing="ij")
    ref = np.zeros((x.size, 3))
    ref[:, 0], ref[:, 1] = x.ravel(), y.ravel()
    return ref, d


def track(ref, d, flagged, angle, plastic, max_bands=1, cell=0.05, state=None, band_seed=None, symmetry=None):
    """One call of the tracker; returns the points added, each point's band seed and the states."""
    n = ref.shape[0]
    if state is None:
        state = np.zeros((n, len(dp.STATE_NAMES)))
    state[flagged, SLOTS[1]] = 1.0
    state[:, SLOTS[0]] = plastic
    stress = np.zeros((n, 6))
    stress[:, 1] = -40e3  # uniaxial compression: a shear traction on an inclined plane
    band_angle = np.full(n, angle)
    band_seed = np.full(n, -1, np.int64) if band_seed is None else band_seed
    start, index = bt.neighbours(ref, np.full(n, d))
    width = np.full(n, bt.BAND_WIDTH_CELLS * cell)
    edge = bt.edge_points(start)
    if symmetry is not None:
        edge[symmetry & (edge > 0)] = bt.EDGE_SYMMETRY
    added = bt.track_bands(ref, width, start, index, edge, cell, stress, state, state.copy(),
                           band_angle, band_seed, SLOTS, math.tan(math.radians(20.0)), max_bands,
                           np.zeros(n, np.int64), np.zeros(n, np.bool_))
    return added, band_seed, state


@pytest.mark.parametrize("angle_deg", [140.0, 125.0, 90.0])
def test_a_band_through_a_bifurcated_zone_is_straight_and_its_areas_add_up_to_its_length(angle_deg):
    ref, d = arrangement()
    angle = math.radians(angle_deg)
    plastic = np.zeros(ref.shape[0])
    middle = np.argmin(np.hypot(ref[:, 0] - 0.5, ref[:, 1] - 0.5))
    plastic[middle] = 1e-3  # the seed: the most strained point
    added, seed, state = track(ref, d, np.ones(ref.shape[0], bool), angle, plastic)
    embedded = seed >= 0
    assert added == embedded.sum() and np.all(seed[embedded] == middle)
    n = np.array([math.cos(angle), math.sin(angle)])
    offset = (ref[embedded, :2] - ref[middle, :2]) @ n
    length = bt.BAND_WIDTH_CELLS * 0.05 * max(abs(n[0]), abs(n[1]))
    assert np.all(np.abs(offset) <= 0.5 * length + 1e-12)  # the strip of the band's line
    assert np.allclose(state[embedded, FIRST], n[0]) and np.allclose(state[embedded, FIRST + 1], n[1])
    assert np.allclose(state[embedded, FIRST + 2], length)
    # the discontinuities' areas V / L add up to the line's length across the square, to a point
    chord = 1.0 / max(abs(n[0]), abs(n[1]))
    assert np.sum(d * d / state[embedded, FIRST + 2]) == pytest.approx(chord, abs=2 * d / max(abs(n[0]), abs(n[1])))


def test_a_band_starts_once_it_can_cross_the_body_and_then_grows_into_newly_bifurcated_points():
    ref, d = arrangement()
    angle = math.radians(135.0)
    plastic = np.full(ref.shape[0], 1e-4)
    corner = np.argmin(np.hypot(ref[:, 0], ref[:, 1]))
    plastic[corner] = 1e-3
    # half the diagonal has bifurcated: no band yet, its points stay in the bulk
    added, seed, state = track(ref, d, ref[:, 0] < 0.5, angle, plastic)
    assert added == 0 and np.all(seed < 0)
    # a strip of bifurcated points across the square: the band from the corner along the diagonal
    on_diagonal = np.abs(ref[:, 0] - ref[:, 1]) < 0.1
    added, seed, state = track(ref, d, on_diagonal, angle, plastic, state=state)
    assert added > 0 and np.all(seed[seed >= 0] == corner)
    assert np.max(ref[seed >= 0, 0]) > 0.95
    # more points bifurcate next to the band's line: the band fills its strip there, no new band starts
    before = (seed >= 0).sum()
    added, seed, state = track(ref, d, np.ones(ref.shape[0], bool), angle, plastic, state=state, band_seed=seed.copy())
    assert np.all(seed[seed >= 0] == corner) and (seed >= 0).sum() == before + added


def test_bands_start_in_separate_zones_up_to_the_limit():
    ref, d = arrangement()
    flagged = (np.abs(ref[:, 1] - 0.2) < 0.1) | (np.abs(ref[:, 1] - 0.8) < 0.1)  # two zones across, apart
    plastic = np.where(flagged, 1e-4, 0.0)
    for limit, expected in ((1, 1), (2, 2), (5, 2)):
        _, seed, _ = track(ref, d, flagged, math.radians(90.0), plastic, max_bands=limit)
        assert len(set(seed[seed >= 0].tolist())) == expected


def test_a_band_between_two_symmetry_planes_does_not_start():
    """In a quarter model such a band closes on its mirror images (a diamond) instead of crossing."""
    ref, d = arrangement()
    flagged = ref[:, 0] + ref[:, 1] < 0.45
    plastic = np.where(flagged, 1e-4, 0.0)
    seed = np.argmin(np.hypot(ref[:, 0] - 0.0125, ref[:, 1] - 0.2125))
    plastic[seed] = 1e-3
    symmetry = (ref[:, 0] < d) | (ref[:, 1] < d)
    added, band_seed, _ = track(ref, d, flagged, math.radians(45.0), plastic, symmetry=symmetry)
    assert added == 0 and np.all(band_seed < 0)
    # the same strip between free faces crosses the body
    added, band_seed, _ = track(ref, d, flagged, math.radians(45.0), plastic)
    assert added > 0 and np.all(band_seed[band_seed >= 0] == seed)
