"""Shared pieces of the scenario schemas.

Every scenario model forbids unknown keys, so a typo is an error rather than a silently ignored
setting, and every physical field states its SI unit in its description (shown by
``poromech check`` and written as a comment into the resolved ``scenario.toml``).

The tables are strict, so ``poromech check`` and ``poromech run`` give the same verdict before any
work is done:

* types are not coerced: ``true`` is not a number, ``"5"`` is not a number, ``2.5`` is not a count;
* numbers are finite (a key that documents NaN, such as a mixed-control target, says so with
  :data:`NanAllowed`);
* a non-zero number lies inside the admissible magnitude of its unit (:data:`ADMISSIBLE_MAGNITUDE`,
  read from the ``[unit]`` of its description), a range wide enough for any soil, rock or packing
  but narrow enough that no product of such numbers overflows; counts are at most
  :data:`LARGEST_COUNT`;
* lists of times are finite, positive and increasing (:data:`IncreasingTimes`).
"""

from __future__ import annotations

import itertools
import re
from typing import Annotated, Any, Literal, get_args

import numpy as np
from pydantic import (AfterValidator, AliasChoices, AllowInfNan, BaseModel, ConfigDict, Field, ValidationInfo, field_validator,
                      model_validator)

# unit written in a description -> (smallest, largest) magnitude of a non-zero value in that unit
ADMISSIBLE_MAGNITUDE: dict[str, tuple[float, float]] = {
    "-": (1e-15, 1e9),
    "Pa": (1e-6, 1e21),  # 1e20 Pa stands for an incompressible constituent
    "1/Pa": (1e-25, 1e3),
    "Pa s": (1e-8, 1e8),
    "m": (1e-9, 1e5),
    "m^2": (1e-30, 1e6),
    "m^3": (1e-27, 1e15),
    "m/s": (1e-15, 1e6),
    "m/s^2": (1e-9, 1e6),
    "N": (1e-9, 1e15),
    "m^2/s": (1e-20, 1e6),
    "s": (1e-12, 1e12),
    "kg/m^3": (1e-3, 1e5),
    "N/m": (1e-6, 1e15),
    "J/m^2": (1e-6, 1e9),  # fracture energies: soils about 1-1,000, rocks up to 1e5
    "N/m^3": (1e-3, 1e8),
    "deg": (1e-9, 360.0),
    "px": (1e-3, 1e5),  # image pixels
}
LARGEST_COUNT = 10**9
_UNIT = re.compile(r"\[([^\]]+)\]")


def unit_of(description: str | None) -> str | None:
    """The first ``[unit]`` of a field description that is a known unit, else None."""
    for candidate in _UNIT.findall(description or ""):
        if candidate in ADMISSIBLE_MAGNITUDE:
            return candidate
    return None


def _leaf_types(annotation: Any) -> set[Any]:
    args = get_args(annotation)
    if not args:
        return {annotation}
    found: set[Any] = set()
    for arg in args:
        found |= _leaf_types(arg)
    return found


def _numbers_in(value: Any) -> list[float | int]:
    if isinstance(value, bool):
        return []
    if isinstance(value, (int, float)):
        return [value]
    if isinstance(value, (list, tuple)):
        return [n for item in value for n in _numbers_in(item)]
    return []


def magnitude_error(number: float, unit: str) -> str | None:
    """Why a non-zero ``number`` lies outside the admissible magnitude of ``unit``, or None."""
    low, high = ADMISSIBLE_MAGNITUDE[unit]
    if number != 0 and number == number and not low <= abs(number) <= high:
        return f"outside the admissible magnitude for [{unit}]: {low:g} to {high:g} (or 0)"
    return None


class StrictModel(BaseModel):
    """Base for scenario tables: unknown keys are errors, types are strict, numbers finite and
    inside the admissible magnitude of their unit, assignments are validated."""

    model_config = ConfigDict(extra="forbid", validate_assignment=True, validate_default=True, strict=True,
                              allow_inf_nan=False)

    @field_validator("*", mode="after")
    @classmethod
    def _admissible_magnitude(cls, value: Any, info: ValidationInfo) -> Any:
        field = cls.model_fields[info.field_name]
        leaves = _leaf_types(field.annotation)
        if float in leaves:
            unit = unit_of(field.description)
            if unit is None:
                return value
            for number in _numbers_in(value):
                if (problem := magnitude_error(number, unit)) is not None:
                    raise ValueError(problem)
        elif int in leaves:
            for number in _numbers_in(value):
                if abs(number) > LARGEST_COUNT:
                    raise ValueError(f"more than the largest admissible count, {LARGEST_COUNT:.0e}")
        return value


def _increasing(values: list[float]) -> list[float]:
    if any(v <= 0 for v in values):
        raise ValueError("every entry must be positive")
    if any(b <= a for a, b in zip(values, values[1:])):
        raise ValueError("entries must increase strictly")
    return values


#: a list of output times, strains or travels: positive and strictly increasing
IncreasingTimes = Annotated[list[float], AfterValidator(_increasing)]
#: a float that may be NaN (the key's description says what NaN means)
NanAllowed = Annotated[float, AllowInfNan(True)]


class RandomCasesSpec(StrictModel):
    """A Monte Carlo study: ``count`` cases in which ``key`` takes integers drawn by a generator
    seeded with ``seed`` (e.g. a packing's random seed), the same on every machine."""

    key: str = Field(description="dotted key that takes the drawn integers, e.g. 'packing.seed'")
    count: int = Field(ge=1, le=10_000, description="number of cases [-]")
    seed: int = Field(0, ge=0, description="seed of the generator that draws the key's values [-]")


class SweepSpec(StrictModel):
    """The cases of a study: the scenario once per value of one key (``key``, ``values``: three
    suctions, three meshes), per combination of several keys' values (``keys``, ``mode =
    "grid"``: every combination; ``"zip"``: the i-th values together), or per random draw
    (``random``). Written as ``[sweep]`` or ``[study]``."""

    key: str | None = Field(None, description="dotted key of the scenario to vary, e.g. 'state.suction'")
    values: list[float | int | str] | None = Field(None, min_length=1, description="values the key takes, one run each")
    keys: dict[str, Annotated[list[float | int | str], Field(min_length=1)]] | None = Field(
        None, min_length=1, description="several dotted keys and the values each takes")
    mode: Literal["grid", "zip"] = Field("grid", description="keys: every combination (grid) or the i-th values together (zip)")
    random: RandomCasesSpec | None = None

    @model_validator(mode="after")
    def _one_kind(self) -> "SweepSpec":
        given = [name for name, present in (("key", self.key is not None or self.values is not None),
                                            ("keys", self.keys is not None), ("random", self.random is not None)) if present]
        if len(given) != 1:
            raise ValueError("give one of key with values (one key), keys (several) or random (a Monte Carlo study)")
        if given == ["key"] and (self.key is None or self.values is None):
            raise ValueError("key and values go together")
        if self.keys is not None and self.mode == "zip" and len({len(v) for v in self.keys.values()}) != 1:
            lengths = {k: len(v) for k, v in self.keys.items()}
            raise ValueError(f"mode = 'zip' takes the i-th value of every key: give them as many values (got {lengths})")
        return self

    def cases(self) -> list[dict[str, float | int | str]]:
        """Each case's values by dotted key, in the study's order."""
        if self.key is not None:
            return [{self.key: v} for v in self.values]
        if self.random is not None:
            draws = np.random.default_rng(self.random.seed).integers(0, 2**31 - 1, self.random.count)
            return [{self.random.key: int(v)} for v in draws]
        names = list(self.keys)
        rows = zip(*self.keys.values()) if self.mode == "zip" else itertools.product(*self.keys.values())
        return [dict(zip(names, row)) for row in rows]

    def values_of(self, key: str) -> list | None:
        """The values ``key`` takes over the cases (in order, once each), or None if it is not varied."""
        seen = []
        for case in self.cases():
            if key in case and case[key] not in seen:
                seen.append(case[key])
        return seen or None


def study_field():
    """The scenario's ``[sweep]`` / ``[study]`` table (:class:`SweepSpec`)."""
    return Field(None, validation_alias=AliasChoices("sweep", "study"),
                 description="the cases: one key's values, several keys' (grid or zip) or random draws")


class VanGenuchtenSpec(StrictModel):
    """Van Genuchten retention with Mualem relative permeability, the fields every table of an
    unsaturated soil shares (``poromech.porous_media.retention``)."""

    air_entry_pressure: float = Field(gt=0, description="van Genuchten s_a [Pa]")
    n: float = Field(gt=1, description="van Genuchten n [-]")
    m: float | None = Field(None, gt=0, lt=1, description="van Genuchten m [-]; default 1 - 1/n")
    residual_saturation: float = Field(0.0, ge=0, lt=1, description="S_res [-]")

    @property
    def m_value(self) -> float:
        """m, or 1 - 1/n when not given [-]."""
        return self.m if self.m is not None else 1.0 - 1.0 / self.n

    def curve(self):
        """The retention curve (``poromech.porous_media.retention.VanGenuchtenCurve``)."""
        from ..porous_media.retention import VanGenuchtenCurve

        return VanGenuchtenCurve(self.air_entry_pressure, self.n, self.m_value, self.residual_saturation)

    def soil(self, porosity: float, permeability: float, viscosity: float, storage: float):
        """The soil as the flow solvers take it (``poromech.porous_media.retention.VanGenuchtenSoil``)."""
        from ..porous_media.retention import VanGenuchtenSoil

        return VanGenuchtenSoil(self.air_entry_pressure, self.n, self.m_value, porosity, permeability, viscosity,
                                self.residual_saturation, storage)


class PoreAirSpec(StrictModel):
    """The pore air of an unsaturated body: passive (at atmospheric pressure) or active (a second
    flowing, compressible phase), the fields every coupled table with unsaturated flow shares."""

    air: Literal["passive", "active"] = Field("passive", description="pore air at atmospheric pressure, or a second flowing phase")
    air_viscosity: float = Field(1.8e-5, gt=0, description="active air: dynamic viscosity mu_a [Pa s]")
    atmospheric_pressure: float = Field(101325.0, gt=0, description="active air: absolute pressure of the atmosphere [Pa]")

    def pore_air(self):
        """The active pore air (``poromech.porous_media.pore_air.PoreAir``), or None when passive."""
        from ..porous_media.pore_air import PoreAir

        return PoreAir(self.air_viscosity, self.atmospheric_pressure) if self.air == "active" else None


def input_file(value, info: ValidationInfo, what: str = "file"):
    """An input path of a scenario: relative to the scenario's folder (``base_dir`` in the
    validation context), resolved, and an existing file (ValueError naming it otherwise)."""
    from pathlib import Path

    base = (info.context or {}).get("base_dir")
    if not value.is_absolute() and base is not None:
        value = Path(base) / value
    value = value.resolve()
    if not value.is_file():
        raise ValueError(f"{what} not found: {value}")
    return value


def require_whole_cells(lengths: dict[str, float], spacing: float, spacing_name: str) -> None:
    """Raise ValueError unless every named length [m] is a whole number (>= 1) of ``spacing``."""
    for name, length in lengths.items():
        cells = length / spacing
        if abs(cells - round(cells)) > 1e-6 or round(cells) < 1:
            raise ValueError(f"{name} = {length:g} m is not a whole number of {spacing_name} = {spacing:g} m")
