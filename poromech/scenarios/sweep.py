"""Expand a scenario with a ``[sweep]`` or ``[study]`` table into one validated scenario per case."""

from __future__ import annotations

from pydantic import BaseModel, ValidationError


def _labels(keys: list[str]) -> dict[str, str]:
    """Each key's name in case labels: its last part, or the whole key where two last parts agree."""
    last = [k.split(".")[-1] for k in keys]
    return {k: (name if last.count(name) == 1 else k) for k, name in zip(keys, last)}


def _format(value) -> str:
    return f"{value:g}" if isinstance(value, (int, float)) and not isinstance(value, bool) else str(value)


def expand_sweep(scenario: BaseModel) -> list[tuple[str, BaseModel]]:
    """[(label, variant)]: the scenario once per case of its ``[sweep]`` / ``[study]`` table
    (``[("", scenario)]`` without one), labelled ``name=value`` per varied key, joined by
    commas. Every variant is validated; a bad key or value raises ValueError naming the case."""
    sweep = getattr(scenario, "sweep", None)
    if sweep is None:
        return [("", scenario)]
    cls = type(scenario)
    assignments = sweep.cases()
    keys = list(dict.fromkeys(k for case in assignments for k in case))
    for key in keys:
        if key.split(".")[0] in ("kind", "sweep", "study"):
            raise ValueError(f"a study cannot vary {key!r}")
    names = _labels(keys)
    cases, seen = [], set()
    for assignment in assignments:
        data = scenario.model_dump(exclude={"sweep"})
        for key, value in assignment.items():
            parts = key.split(".")
            node = data
            for part in parts[:-1]:
                if not isinstance(node.get(part), dict):
                    raise ValueError(f"study key {key!r}: no table {part!r} in the scenario")
                node = node[part]
            if parts[-1] not in node:
                raise ValueError(f"study key {key!r}: no key {parts[-1]!r} in the scenario")
            node[parts[-1]] = value
        label = ",".join(f"{names[k]}={_format(v)}" for k, v in assignment.items())
        if label in seen:
            raise ValueError(f"the study has the case {label} twice")
        seen.add(label)
        try:
            variant = cls.model_validate(data)
        except ValidationError as exc:
            problems = "; ".join(f"{'.'.join(map(str, e['loc']))}: {e['msg']}" for e in exc.errors())
            raise ValueError(f"study case {label}: {problems}") from None
        cases.append((label, variant))
    return cases


def pretty_label(label: str) -> str:
    """'suction=30000' -> 'suction 30 kPa', 'spacing=0.004' -> 'spacing 0.4 cm',
    'platen_velocity=0.015' -> 'platen velocity 15 mm/s' (for figures); a case of several keys,
    'suction=30000,spacing=0.004' -> 'suction 30 kPa, spacing 0.4 cm'."""
    if "," in label:
        return ", ".join(pretty_label(part) for part in label.split(","))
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
