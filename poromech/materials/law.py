"""A point-wise law ready to run: its Numba kernel, parameter vector and state layout.

Every discretisation (single-point driver, peridynamics, MPM) takes a :class:`Law`, so one
implementation of each constitutive model serves them all. The kernel signature is documented in
``poromech.materials.elastic``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np


@dataclass(frozen=True)
class Law:
    name: str
    update: Callable[..., int]
    params: np.ndarray
    state_names: tuple[str, ...]
    initial_state: np.ndarray
    suction_index: int | None = None  # state slot holding the suction [Pa], if the law reads one
    saturation_index: int | None = None  # state slot holding the degree of saturation [-]

    def __post_init__(self) -> None:
        if self.initial_state.shape != (len(self.state_names),):
            raise ValueError(f"{self.name}: initial state has {self.initial_state.shape} entries, expected {len(self.state_names)}")

    def state_index(self, name: str) -> int:
        return self.state_names.index(name)
