"""Read, override, validate and write scenarios.

A scenario is a TOML file (or the name of a built-in example) whose ``kind`` selects the schema and
the solver. Errors are raised as :class:`ScenarioError` with one line per problem, naming the
dotted key, the value found and what was expected, so the CLI can print them without a traceback.
"""

from __future__ import annotations

import importlib
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Literal, get_args, get_origin

import tomlkit
from pydantic import BaseModel, ValidationError

from ..resources import MemoryEstimate

EXAMPLES_DIR = Path(__file__).resolve().parent.parent / "examples"

# kind -> (module, model class, function that runs it); modules are imported on demand so that
# `poromech examples` and `check` of a light scenario do not pay for compiling kernels.
KINDS: dict[str, tuple[str, str]] = {
    "terzaghi": ("poromech.scenarios.terzaghi", "TerzaghiScenario"),
    "consolidation-fit": ("poromech.scenarios.consolidation_fit", "ConsolidationFitScenario"),
    "material-point": ("poromech.scenarios.material_point", "MaterialPointScenario"),
    "pd-compression": ("poromech.scenarios.pd_compression", "PDCompressionScenario"),
    "pd-consolidation": ("poromech.scenarios.pd_consolidation", "PDConsolidationScenario"),
    "pd-unsaturated-flow": ("poromech.scenarios.pd_unsaturated_flow", "PDUnsaturatedFlowScenario"),
    "pd-desiccation": ("poromech.scenarios.pd_desiccation", "PDDesiccationScenario"),
    "dem-oedometer": ("poromech.scenarios.dem_oedometer", "DEMOedometerScenario"),
    "dem-consolidation": ("poromech.scenarios.dem_consolidation", "DEMConsolidationScenario"),
    "lsdem-oedometer": ("poromech.scenarios.lsdem_oedometer", "LSDEMOedometerScenario"),
    "gem": ("poromech.scenarios.gem", "GEMScenario"),
    "image-gem": ("poromech.scenarios.image_gem", "ImageGEMScenario"),
    "mpm-consolidation": ("poromech.scenarios.mpm_consolidation", "MPMConsolidationScenario"),
    "mpm-compression": ("poromech.scenarios.mpm_compression", "MPMCompressionScenario"),
    "mpm-wave": ("poromech.scenarios.mpm_wave", "MPMWaveScenario"),
    "problem": ("poromech.scenarios.problem", "ProblemScenario"),
}


class ScenarioError(ValueError):
    """A scenario cannot be used as given; the message is meant for the user as it is."""


@dataclass(frozen=True)
class Scenario:
    model: BaseModel
    origin: str  # file path or example name, for messages
    base_dir: Path  # folder that relative paths in the file refer to
    memory: MemoryEstimate = MemoryEstimate()  # peak bytes of the run's own arrays

    @property
    def kind(self) -> str:
        """The scenario kind (the TOML file's ``kind``)."""
        return self.model.kind  # type: ignore[attr-defined]

    def runner(self):
        """The ``run`` function of the scenario kind's module."""
        module, _ = KINDS[self.kind]
        return importlib.import_module(module).run


def example_path(name: str) -> Path | None:
    """The path of the built-in example ``name``, or None."""
    candidate = EXAMPLES_DIR / f"{name}.toml"
    return candidate if candidate.is_file() else None


def list_examples() -> list[tuple[str, str, str, Path]]:
    """(name, kind, title, path) of every built-in example."""
    rows = []
    for path in sorted(EXAMPLES_DIR.glob("*.toml")):
        with path.open("rb") as handle:
            data = tomllib.load(handle)
        rows.append((path.stem, str(data.get("kind", "?")), str(data.get("title", "")), path))
    return rows


def resolve_source(source: str) -> Path:
    """A path to a TOML file, or the name of a built-in example."""
    path = Path(source)
    if path.is_file():
        return path
    example = example_path(source)
    if example is not None:
        return example
    names = ", ".join(name for name, *_ in list_examples())
    raise ScenarioError(f"{source}: no such file, nor a built-in example (examples: {names})")


LARGEST_SCENARIO_BYTES = 1_000_000  # a scenario is a page of text; anything larger is not one


def read_toml(path: Path) -> dict[str, Any]:
    """The TOML table of a scenario file; refuses (without quoting it) a file that is not
    UTF-8 text, not TOML, or larger than any scenario."""
    try:
        with path.open("rb") as handle:
            raw = handle.read(LARGEST_SCENARIO_BYTES + 1)
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot be read: {exc.strerror}") from None
    if len(raw) > LARGEST_SCENARIO_BYTES:
        raise ScenarioError(f"{path}: larger than {LARGEST_SCENARIO_BYTES // 1000} kB: not a scenario file")
    try:
        return tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError:
        raise ScenarioError(f"{path}: not a scenario file (not UTF-8 text)") from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: not valid TOML: {exc}") from None


def _parse_value(text: str) -> Any:
    """A --set value is read as a TOML value (number, bool, string, list, inline table); anything
    that is not valid TOML is taken as a bare string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def apply_overrides(data: dict[str, Any], overrides: Iterable[str]) -> dict[str, Any]:
    """Apply ``dotted.key=value`` assignments (validated later with the rest of the file)."""
    for item in overrides:
        key, sep, raw = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ScenarioError(f"--set {item!r}: expected dotted.key=value")
        parts = key.split(".")
        node = data
        for depth, part in enumerate(parts[:-1]):
            child = node.setdefault(part, {})
            if not isinstance(child, dict):
                raise ScenarioError(f"--set {key}: '{'.'.join(parts[: depth + 1])}' is a value, not a table")
            node = child
        node[parts[-1]] = _parse_value(raw.strip())
    return data


def _model_class(kind: Any, origin: str) -> type[BaseModel]:
    if kind is None:
        raise ScenarioError(f"{origin}: kind: missing required key; expected one of {', '.join(KINDS)}")
    if kind not in KINDS:
        raise ScenarioError(f"{origin}: kind = {kind!r}: unknown kind; expected one of {', '.join(KINDS)}")
    module, cls = KINDS[kind]
    return getattr(importlib.import_module(module), cls)


def _models_in(annotation: Any) -> list[type[BaseModel]]:
    """The pydantic models an annotation can hold (through Optional, Union, list, Annotated)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    found: list[type[BaseModel]] = []
    for arg in getattr(annotation, "__args__", ()) or ():
        found.extend(_models_in(arg))
    return found


def _walk(model: type[BaseModel], loc: tuple) -> tuple[list[str], list[type[BaseModel]]]:
    """Follow an error location through the schema: the user-facing key parts (without the tags
    pydantic adds for discriminated unions) and the candidate models at its end."""
    candidates: list[type[BaseModel]] = [model]
    parts: list[str] = []
    for part in loc:
        if isinstance(part, int):
            parts.append(f"[{part}]")
            continue
        owners = [c for c in candidates if part in c.model_fields]
        # a discriminated-union tag such as 'cam-clay' (or 'displacement', also a field of one member):
        # keep the member it names
        tagged = [c for c in candidates if any(part in get_args(f.annotation) for f in c.model_fields.values()
                                               if get_origin(f.annotation) is Literal)] if len(candidates) > 1 else []
        if tagged or not owners:
            candidates = tagged or candidates
            continue
        parts.append(part)
        candidates = [m for owner in owners for m in _models_in(owner.model_fields[part].annotation)]
    return parts, candidates


def _describe(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def format_validation_error(exc: ValidationError, model: type[BaseModel], origin: str) -> str:
    """One message per pydantic error that names the key (its dotted path), the value given and what
    was expected, with close key names for a misspelt one; ``origin`` names the file."""
    lines = []
    for err in exc.errors():
        loc = tuple(err["loc"])
        kind = err["type"]
        target = loc[:-1] if kind == "extra_forbidden" else loc
        parts, candidates = _walk(model, target)
        if kind == "extra_forbidden":
            parts.append(str(loc[-1]))
        key = ".".join(parts).replace(".[", "[")
        prefix = f"{origin}: {key}" if key else origin
        if kind == "extra_forbidden":
            allowed = sorted({name for c in candidates for name in c.model_fields})
            hint = f"; expected one of: {', '.join(allowed)}" if allowed else ""
            lines.append(f"{prefix}: unknown key{hint}")
        elif kind == "missing":
            lines.append(f"{prefix}: missing required key")
        else:
            msg = err["msg"]
            if msg.startswith("Value error, "):
                msg = msg[len("Value error, "):]
            if isinstance(err.get("input"), dict) or not key:
                lines.append(f"{prefix}: {msg}")
            else:
                lines.append(f"{prefix} = {_describe(err.get('input'))}: {msg}")
    return "\n".join(lines)


def validate(data: dict[str, Any], origin: str, base_dir: Path) -> Scenario:
    """The validated scenario, or ScenarioError: the schema, then the kind's ``preflight``
    (the checks that need more than one table: input files read as the data they claim to be,
    a sweep's cases) and its memory estimate against the memory available. ``check`` and ``run``
    both come here, so they give the same verdict."""
    model_cls = _model_class(data.get("kind"), origin)
    try:
        model = model_cls.model_validate(data, context={"base_dir": base_dir})
    except ValidationError as exc:
        raise ScenarioError(format_validation_error(exc, model_cls, origin)) from None
    try:
        memory = importlib.import_module(KINDS[model.kind][0]).preflight(model)  # type: ignore[attr-defined]
    except ValueError as exc:
        raise ScenarioError(f"{origin}: {exc}") from None
    refusal = memory.refusal()
    if refusal is not None:
        raise ScenarioError(f"{origin}: {memory.size_key}: {refusal}")
    return Scenario(model=model, origin=origin, base_dir=base_dir, memory=memory)


def load(source: str, overrides: Iterable[str] = ()) -> Scenario:
    """Load a scenario file or built-in example, apply ``--set`` overrides and validate it."""
    path = resolve_source(source)
    data = apply_overrides(read_toml(path), overrides)
    return validate(data, str(path) if Path(source).is_file() else source, path.resolve().parent)


# -- writing the resolved scenario -------------------------------------------------------------
def _toml_value(value: Any) -> Any:
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, float) and math.isinf(value):
        return value
    if isinstance(value, (list, tuple)):
        return [_toml_value(v) for v in value]
    return value


def _fill_table(table: Any, model: BaseModel) -> None:
    for name, info in type(model).model_fields.items():
        value = getattr(model, name)
        if value is None:
            continue  # TOML has no null; absent means "not given"
        if isinstance(value, BaseModel):
            sub = tomlkit.table()
            if info.description:
                sub.comment(info.description)
            _fill_table(sub, value)
            table.add(name, sub)
        elif isinstance(value, dict) and value and all(isinstance(v, BaseModel) for v in value.values()):
            sub = tomlkit.table()  # named tables, e.g. [materials.clay]
            for key, entry in value.items():
                inner = tomlkit.table()
                _fill_table(inner, entry)
                sub.add(key, inner)
            table.add(name, sub)
        elif isinstance(value, list) and value and isinstance(value[0], BaseModel):
            array = tomlkit.aot()
            for entry in value:
                sub = tomlkit.table()
                _fill_table(sub, entry)
                array.append(sub)
            table.add(name, array)
        else:
            item = tomlkit.item(_toml_value(value))
            if info.description:
                item.comment(info.description)
            table.add(name, item)


def dump_toml(model: BaseModel) -> str:
    """The fully resolved scenario (defaults filled in) as TOML, each key commented with its
    description and unit."""
    doc = tomlkit.document()
    doc.add(tomlkit.comment("Resolved poromech scenario: every default filled in; units in the comments."))
    _fill_table(doc, model)
    return tomlkit.dumps(doc)
