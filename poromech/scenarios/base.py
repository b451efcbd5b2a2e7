"""Shared pieces of the scenario schemas.

Every scenario model forbids unknown keys, so a typo is an error rather than a silently ignored
setting, and every physical field states its SI unit in its description (shown by
``poromech check`` and written as a comment into the resolved ``scenario.toml``).
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field


class StrictModel(BaseModel):
    """Base for scenario tables: unknown keys are errors, assignments are validated."""

    model_config = ConfigDict(extra="forbid", validate_assignment=True, validate_default=True)


class SweepSpec(StrictModel):
    """Run the same scenario once per value of one key (e.g. three suctions or three meshes)."""

    key: str = Field(description="dotted key of the scenario to vary, e.g. 'state.suction'")
    values: list[float | int | str] = Field(min_length=1, description="values the key takes, one run each")


def require_whole_cells(lengths: dict[str, float], spacing: float, spacing_name: str) -> None:
    """Raise ValueError unless every named length [m] is a whole number (>= 1) of ``spacing``."""
    for name, length in lengths.items():
        cells = length / spacing
        if abs(cells - round(cells)) > 1e-6 or round(cells) < 1:
            raise ValueError(f"{name} = {length:g} m is not a whole number of {spacing_name} = {spacing:g} m")
