"""Expand a scenario with a ``[sweep]`` table into one validated scenario per value."""

from __future__ import annotations

from pydantic import BaseModel, ValidationError


def expand_sweep(scenario: BaseModel) -> list[tuple[str, BaseModel]]:
    """[(label, variant)]: the scenario once per ``sweep.values`` entry (``[("", scenario)]``
    without a sweep). Every variant is validated; a bad key or value raises ValueError."""
    sweep = getattr(scenario, "sweep", None)
    if sweep is None:
        return [("", scenario)]
    cls = type(scenario)
    parts = sweep.key.split(".")
    if parts[0] in ("kind", "sweep"):
        raise ValueError("sweep.key cannot be 'kind' or 'sweep'")
    cases = []
    for value in sweep.values:
        data = scenario.model_dump(exclude={"sweep"})
        node = data
        for part in parts[:-1]:
            if not isinstance(node.get(part), dict):
                raise ValueError(f"sweep.key = {sweep.key!r}: no table {part!r} in the scenario")
            node = node[part]
        if parts[-1] not in node:
            raise ValueError(f"sweep.key = {sweep.key!r}: no key {parts[-1]!r} in the scenario")
        node[parts[-1]] = value
        label = f"{parts[-1]}={value:g}" if isinstance(value, (int, float)) else f"{parts[-1]}={value}"
        try:
            variant = cls.model_validate(data)
        except ValidationError as exc:
            problems = "; ".join(f"{'.'.join(map(str, e['loc']))}: {e['msg']}" for e in exc.errors())
            raise ValueError(f"sweep case {label}: {problems}") from None
        cases.append((label, variant))
    return cases


def pretty_label(label: str) -> str:
    """'suction=30000' -> 'suction 30 kPa', 'spacing=0.004' -> 'spacing 0.4 cm',
    'platen_velocity=0.015' -> 'platen velocity 15 mm/s' (for figures)."""
    key, sep, value = label.partition("=")
    if not sep:
        return label
    try:
        number = float(value)
    except ValueError:
        return f"{key.replace('_', ' ')} {value}"
    name = key.replace("_", " ")
    if key.endswith(("suction", "pressure", "stress", "modulus", "cohesion")):
        return f"{name} {number / 1e3:g} kPa"
    if key in ("spacing", "horizon", "width", "height", "thickness", "radius"):
        return f"{name} {number * 100:g} cm"
    if key.endswith("velocity"):
        return f"{name} {number * 1e3:g} mm/s"
    return f"{name} {number:g}"
