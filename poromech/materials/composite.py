"""Several constitutive laws in one body of points: each point follows the law of its material.

A discretisation compiles its point loop for one law (:mod:`poromech.materials.compiled`), so a
problem of several materials (a stiff layer over a soft one, a concrete footing on clay) hands
it a :class:`CompositeLaw`: one kernel that reads each point's material from its state and calls
that material's update. It is built from pairs, ``(first, rest)``, ``rest`` a law or another
pair, so that any number of materials compiles from one template and is cached like a single
law.

Layout of a pair: parameters ``[n_first, s_first, *first.params, *rest.params]`` (the first
law's parameter and state counts) and state ``[selector, *first state, *rest state]``, the
selector 0 for the first law's points and 1 for the rest's (a point's material index is the
number of pairs it passes before its law). Every point carries every law's state; a problem has
a handful of materials, so the memory this costs is small against the clarity of one kernel.

The moduli of the composite (``bulk_modulus``, ``shear_modulus``, ``p_wave_modulus``) are those
of its stiffest material, what a stable time step or a relaxation's density needs;
:meth:`CompositeLaw.point_moduli` gives each point its own (the stabilisation of
correspondence peridynamics). Laws that read the suction or that soften once a bifurcation
check fires rely on slots that the discretisation writes by name, and stay single-material.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from .compiled import law_kernel, placeholder
from .law import Law

first_update = placeholder("first_update")
rest_update = placeholder("rest_update")


def _pair_update(params, strain, state_old, stress, state_new, tangent):
    n_first = int(params[0])
    s_first = int(params[1])
    state_new[0] = state_old[0]
    if state_old[0] < 0.5:
        for k in range(1 + s_first, state_old.shape[0]):
            state_new[k] = state_old[k]
        return first_update(params[2:2 + n_first], strain, state_old[1:1 + s_first], stress,
                            state_new[1:1 + s_first], tangent)
    for k in range(1, 1 + s_first):
        state_new[k] = state_old[k]
    return rest_update(params[2 + n_first:], strain, state_old[1 + s_first:], stress, state_new[1 + s_first:], tangent)


def _columns(parts: Sequence[Law]) -> list[slice]:
    """Each part's slots in the composite's state vector (a pair's selector precedes its first law)."""
    out, column = [], 0
    for k, part in enumerate(parts):
        if k < len(parts) - 1:
            column += 1
        out.append(slice(column, column + part.initial_state.size))
        column += part.initial_state.size
    return out


def _material_of(parts: Sequence[Law], states: np.ndarray) -> np.ndarray:
    index = np.full(len(states), len(parts) - 1, np.int64)
    undecided = np.ones(len(states), bool)
    for k, cols in enumerate(_columns(parts)[:-1]):
        here = undecided & (states[:, cols.start - 1] < 0.5)
        index[here] = k
        undecided &= ~here
    return index


def _split(parts: Sequence[Law], states: np.ndarray):
    material = _material_of(parts, states)
    for k, (part, cols) in enumerate(zip(parts, _columns(parts))):
        rows = np.flatnonzero(material == k)
        if rows.size:
            yield part, rows, cols


@dataclass(frozen=True)
class CompositeLaw(Law):
    """The laws ``parts`` (two or more), each point following the one its state selects; build it
    with :func:`composite` and its points' states with :meth:`initial_states`."""

    parts: tuple[Law, ...] = ()

    def material_of(self, states: np.ndarray) -> np.ndarray:
        """Each point's material index (N,) from its state (N, n_state)."""
        return _material_of(self.parts, states)

    def split(self, states: np.ndarray):
        """``(part, rows, its state columns)`` for each material present in ``states``."""
        return _split(self.parts, states)

    def initial_states(self, material: np.ndarray) -> np.ndarray:
        """The initial state (N, n_state) of points of the given material indices (N,)."""
        material = np.asarray(material, np.int64)
        if material.size and not (material.min() >= 0 and material.max() < len(self.parts)):
            raise ValueError(f"material indices must lie in [0, {len(self.parts)}), got {material.min()}..{material.max()}")
        out = np.zeros((material.size, len(self.state_names)))
        for k, (part, cols) in enumerate(zip(self.parts, _columns(self.parts))):
            out[material == k, cols] = part.initial_state
            if k < len(self.parts) - 1:
                out[:, cols.start - 1] = material > k  # the selector: past this pair's first law
        return out

    def report(self, state: np.ndarray, quantity: str) -> np.ndarray:
        """Each point's ``quantity`` from its own law (zero where that law has none)."""
        out = np.zeros(len(state))
        for part, rows, cols in self.split(state):
            out[rows] = part.report(state[rows][:, cols], quantity)
        return out

    def reports(self, quantity: str) -> bool:
        return any(part.reports(quantity) for part in self.parts)

    def plastic_strain(self, state: np.ndarray) -> np.ndarray:
        out = np.zeros((len(state), 6))
        for part, rows, cols in self.split(state):
            out[rows] = part.plastic_strain(state[rows][:, cols])
        return out

    def point_moduli(self, states: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Each point's P-wave and shear moduli [Pa] (N,), (N,)."""
        m, g = np.zeros(len(states)), np.zeros(len(states))
        for part, rows, _ in self.split(states):
            m[rows], g[rows] = part.p_wave_modulus, part.shear_modulus
        return m, g


def point_moduli(law: Law, states: np.ndarray) -> tuple[np.ndarray | float, np.ndarray | float]:
    """The P-wave and shear moduli [Pa] of each point (a composite) or of the law (one material)."""
    if isinstance(law, CompositeLaw):
        return law.point_moduli(states)
    return law.p_wave_modulus, law.shear_modulus


def _rederive(parts: tuple[Law, ...]):
    def rederive(params, states):  # noqa: ARG001 -- each part rederives with its own parameters
        for part, rows, cols in _split(parts, states):
            if part.rederive is not None:
                sub = states[rows, cols]
                part.rederive(part.params, sub)
                states[rows, cols] = sub
    return rederive


def composite(laws: Sequence[Law]) -> CompositeLaw:
    """One law whose points each follow one of ``laws`` (two or more, with constant elasticity),
    the material index of a point being its position in ``laws``."""
    laws = tuple(laws)
    if len(laws) < 2:
        raise ValueError("a composite law needs two or more laws")
    for law in laws:
        if isinstance(law, CompositeLaw):
            raise ValueError("the parts of a composite law are single laws")
        if not law.has_constant_elasticity:
            raise ValueError(f"law {law.name!r} has pressure-dependent elasticity: a problem of several materials needs "
                             "constant moduli (they set each point's stabilisation and the stable step)")
        if law.reads_suction:
            raise ValueError(f"law {law.name!r} reads the suction, which a problem of several materials does not write")
        if law.has_param("softening_trigger") and law.param("softening_trigger") > 0.0:
            raise ValueError(f"law {law.name!r} softens once a bifurcation check fires, which a problem of several "
                             "materials does not run")
    update, params = laws[-1].update, laws[-1].params
    for law in reversed(laws[:-1]):
        update = law_kernel(_pair_update, first_update=law.update, rest_update=update)
        params = np.concatenate([[law.params.size, law.initial_state.size], law.params, params])
    names = []  # each part's slots named after its index, as "1.plastic_shear_strain"
    for k, law in enumerate(laws):
        names += ([f"selector_{k}"] if k < len(laws) - 1 else []) + [f"{k}.{name}" for name in law.state_names]
    stiffest = max(laws, key=lambda law: law.p_wave_modulus)
    return CompositeLaw(
        name=" + ".join(law.name for law in laws), update=update, params=params,
        param_names=tuple(f"p{k}" for k in range(params.size)), state_names=names,
        initial_state=np.zeros(len(names)), bulk_modulus=stiffest.bulk_modulus, shear_modulus=stiffest.shear_modulus,
        rederive=_rederive(laws) if any(law.rederive is not None for law in laws) else None, parts=laws,
    )
