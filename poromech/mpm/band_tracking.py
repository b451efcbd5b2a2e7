"""Band tracking for seed 001's strong decohesion: which bifurcated material points embed a
discontinuity.

The bifurcation check (:func:`poromech.materials.localization.localization_direction`) fires
at once over the whole diffuse plastic zone of a panel, and a discontinuity embedded in every
point of it spreads the fracture energy over an area instead of a band: the dissipation then
grows as the cells shrink (``area / h`` points of ``G_f h`` each), which is the mesh dependence
the decohesion model exists to remove. Embedding is therefore restricted to straight bands of
a few cells' width, grown through the bifurcated zone (a local crack-tracking rule, in the
spirit of the tracking algorithms of embedded-discontinuity finite elements, e.g. Oliver et al.
2002, IJNME 53 / Cervera & Chiumenti 2006, CMAME 196):

- **Seed.** A connected zone of bifurcated points (neighbours within 1.5 point sizes in the
  reference configuration) that holds no band yet starts one at its most strained point (the
  largest accumulated plastic strain, then the lowest index), at the normal its own
  localisation analysis found, once the band's strip of bifurcated points crosses the body:
  both its ends reach the body's edge, one of them a free face or a plate (a strip between two
  symmetry planes closes on its mirror images, a diamond that locks). Until then the zone's
  points stay plastic in the bulk; embedding at the first bifurcation instead made the peak
  depend on the mesh.
- **Growth.** A bifurcated point next to a point of a band embeds that band's discontinuity
  when its centre lies in the band's strip, ``-w/2 <= (X - X_seed) . n < w/2`` with ``w = b
  max(|n_x|, |n_y|)`` and ``b`` the band's width, ``BAND_WIDTH_CELLS`` grid cells. Each of its
  points takes ``L = w`` as its length (:func:`poromech.materials.decohesion.band_length`), so
  that the discontinuity areas ``V / L`` of the strip's points add up to the band's length and
  the band dissipates ``G_f`` per unit length, whatever the cells. The band keeps its seed's
  normal; each point's strengths come from its own traction on that plane
  (:func:`poromech.materials.decohesion.onset`).
- **Width.** The grid's velocity field cannot concentrate a jump in fewer than about three
  cells (GIMP spreads each point over a cell and a point's width). On the seed panel (5 cm
  mesh, bands started at the first bifurcation), a band one point or one cell wide never
  brought the force down, one two cells wide let it fall by 11 % and rise again, three cells
  gave the same post-peak forces on the 5 and 2.5 cm meshes to about 2 %, four cells a lower residual
  and curves less alike (docs/theory_seed001.md).
- Bifurcated points off the bands keep the bulk cone at the cohesion of bifurcation (perfectly
  plastic) and unload once a band softens. At most ``max_bands`` bands start (one for the
  quarter panel, whose symmetry planes mirror it into the full panel's pair).

The rule runs after every bifurcation check, serially over the points: 0.4 ms a check on the
panel's 12,800 points, under 1 % of the steps between checks.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from scipy.spatial import cKDTree

from ..materials import decohesion

NEIGHBOUR_RADIUS = 1.5  # in point sizes: a point's eight neighbours on a regular arrangement
EDGE_NONE, EDGE_OPEN, EDGE_SYMMETRY = 0, 1, 2  # kinds of edge point (edge_points)
BAND_WIDTH_CELLS = 3  # a band's width in grid cells: narrower ones lock on the grid (module docstring)


def neighbours(reference_position: np.ndarray, size: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The points within ``NEIGHBOUR_RADIUS`` point sizes of each other in the x-y plane, as a
    compressed row list ``(start (N + 1,), index)``."""
    n = reference_position.shape[0]
    pairs = cKDTree(reference_position[:, :2]).query_pairs(NEIGHBOUR_RADIUS * float(np.max(size)), output_type="ndarray")
    rows = np.concatenate([pairs[:, 0], pairs[:, 1]])
    cols = np.concatenate([pairs[:, 1], pairs[:, 0]])
    order = np.argsort(rows, kind="stable")
    start = np.zeros(n + 1, np.int64)
    np.cumsum(np.bincount(rows, minlength=n), out=start[1:])
    return start, cols[order].astype(np.int64)


def edge_points(start: np.ndarray) -> np.ndarray:
    """``EDGE_OPEN`` for the points with fewer neighbours than the most any has (the body's edge:
    free faces and plates; the model marks those on its symmetry planes ``EDGE_SYMMETRY``), else
    ``EDGE_NONE``."""
    counts = np.diff(start)
    return np.where(counts < counts.max(initial=0), EDGE_OPEN, EDGE_NONE).astype(np.int8)


@njit(cache=True)
def _on_band(reference, size, p, seed, nx, ny):
    s = (reference[p, 0] - reference[seed, 0]) * nx + (reference[p, 1] - reference[seed, 1]) * ny
    width = decohesion.band_length(size[p], nx, ny)
    s += 1e-6 * width  # a point on an edge of the strip falls on one side whatever the round-off
    return -0.5 * width <= s < 0.5 * width


@njit(cache=True)
def _candidate(state, band_seed, p, i_flag):
    return state[p, i_flag] > 0.5 and band_seed[p] < 0


@njit(cache=True)
def _embed(p, seed, nx, ny, size, stress, state, state_new, band_seed, friction, first):
    decohesion.onset(stress[p], nx, ny, decohesion.band_length(size[p], nx, ny), friction, state[p], first)
    for k in range(state.shape[1]):
        state_new[p, k] = state[p, k]
    band_seed[p] = seed


@njit(cache=True)
def _grow(queue, n_queue, reference, size, start, index, stress, state, state_new, band_seed, i_flag, first, friction):
    """Grows the bands of the points ``queue[:n_queue]`` along their lines, breadth first through
    the bifurcated points next to them; returns the number of points added."""
    head = 0
    added = 0
    while head < n_queue:
        q = queue[head]
        head += 1
        seed = band_seed[q]
        nx, ny = state[seed, first + decohesion.NORMAL_X], state[seed, first + decohesion.NORMAL_Y]
        for k in range(start[q], start[q + 1]):
            p = index[k]
            if _candidate(state, band_seed, p, i_flag) and _on_band(reference, size, p, seed, nx, ny):
                _embed(p, seed, nx, ny, size, stress, state, state_new, band_seed, friction, first)
                queue[n_queue] = p
                n_queue += 1
                added += 1
    return added


@njit(cache=True)
def _strip(seed, nx, ny, reference, size, start, index, state, band_seed, i_flag, members, reached):
    """The bifurcated points connected to ``seed`` within its strip of normal n, into
    ``members``; returns their number (``reached`` marks them)."""
    members[0] = seed
    reached[seed] = True
    count, head = 1, 0
    while head < count:
        q = members[head]
        head += 1
        for k in range(start[q], start[q + 1]):
            p = index[k]
            if not reached[p] and _candidate(state, band_seed, p, i_flag) and _on_band(reference, size, p, seed, nx, ny):
                reached[p] = True
                members[count] = p
                count += 1
    return count


@njit(cache=True)
def _spans(members, count, reference, edge, seed, nx, ny, cell):
    """Whether the strip's points cross the body: both of its ends along the band (within a
    cell) reach the edge, and one of them a free face or a plate (a band between two symmetry
    planes closes on its mirror images instead of crossing)."""
    lo, hi = math.inf, -math.inf
    for k in range(count):
        p = members[k]
        s = (reference[p, 0] - reference[seed, 0]) * -ny + (reference[p, 1] - reference[seed, 1]) * nx
        lo, hi = min(lo, s), max(hi, s)
    lo_kind = hi_kind = EDGE_NONE
    for k in range(count):
        p = members[k]
        if edge[p] != EDGE_NONE:
            s = (reference[p, 0] - reference[seed, 0]) * -ny + (reference[p, 1] - reference[seed, 1]) * nx
            if s <= lo + cell and lo_kind != EDGE_OPEN:
                lo_kind = edge[p]
            if s >= hi - cell and hi_kind != EDGE_OPEN:
                hi_kind = edge[p]
    return (lo_kind != EDGE_NONE and hi_kind != EDGE_NONE and (lo_kind == EDGE_OPEN or hi_kind == EDGE_OPEN)
            and hi - lo > 2.0 * cell)


@njit(cache=True)
def track_bands(reference, size, start, index, edge, cell, stress, state, state_new, band_angle, band_seed, slots,
                friction, max_bands, queue, mark):
    """After a bifurcation check: grows the existing bands into the newly bifurcated points, then
    starts one band in each bifurcated zone without one whose strip crosses the body, while
    fewer than ``max_bands`` exist (module docstring). ``edge`` marks the edge points
    (:func:`edge_points`), ``cell`` is the grid's cell [m]; ``slots`` are the law's
    (accumulated plastic strain, bifurcation flag, -, first discontinuity slot);
    ``band_seed[p]`` is the seed point of ``p``'s band, or -1. Returns the points embedded."""
    i_strain, i_flag, first = slots[0], slots[1], slots[3]
    n = reference.shape[0]
    n_queue = 0
    for p in range(n):
        if band_seed[p] >= 0:
            queue[n_queue] = p
            n_queue += 1
    added = _grow(queue, n_queue, reference, size, start, index, stress, state, state_new, band_seed, i_flag, first,
                  friction)
    bands = 0
    for p in range(n):
        if band_seed[p] == p:
            bands += 1
    # the bifurcated zones that hold no band: flood each from one of its points
    mark[:] = False
    reached = np.zeros(n, np.bool_)
    for p0 in range(n):
        if bands >= max_bands:
            break
        if mark[p0] or not _candidate(state, band_seed, p0, i_flag):
            continue
        mark[p0] = True
        queue[0] = p0
        n_zone, head, has_band, seed = 1, 0, False, p0
        while head < n_zone:
            q = queue[head]
            head += 1
            if state[q, i_strain] > state[seed, i_strain]:
                seed = q
            for k in range(start[q], start[q + 1]):
                p = index[k]
                if band_seed[p] >= 0:
                    has_band = True
                elif not mark[p] and state[p, i_flag] > 0.5:
                    mark[p] = True
                    queue[n_zone] = p
                    n_zone += 1
        if has_band:
            continue
        nx, ny = math.cos(band_angle[seed]), math.sin(band_angle[seed])
        count = _strip(seed, nx, ny, reference, size, start, index, state, band_seed, i_flag, queue, reached)
        for k in range(count):
            reached[queue[k]] = False  # cleared point by point: a zone costs its own size only
        if not _spans(queue, count, reference, edge, seed, nx, ny, cell):
            continue  # not yet a band across the body: its points stay plastic in the bulk
        for k in range(count):
            _embed(queue[k], seed, nx, ny, size, stress, state, state_new, band_seed, friction, first)
        bands += 1
        added += count
    return added
