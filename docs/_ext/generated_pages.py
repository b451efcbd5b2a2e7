"""Pages generated from the code when the documentation builds: the scenario reference (every
kind's schema: every key with its type, default, bounds and description, the unit in brackets)
and one page per built-in example (its comment header, its resolved TOML with every key's
description and unit, the figures it draws where the docs keep them). Written into ``docs/generated/`` (not tracked) at ``builder-inited``,
so they can never drift from the schemas and the example files."""

from __future__ import annotations

import importlib
import tomllib
from pathlib import Path
from types import UnionType
from typing import Any, Literal, Union, get_args, get_origin

from pydantic import BaseModel
from pydantic_core import PydanticUndefined

# the figures in docs/figures that each example draws (the rest draw theirs into their result directory)
EXAMPLE_FIGURES = {
    "pd-unsaturated-compression": ["pd_load_curves.png", "pd_plastic_shear_strain.png"],
    "terzaghi": ["terzaghi_isochrones.png"],
    "unsaturated-triaxial": ["unsaturated_triaxial_q.png"],
    "mpm-compression": ["mpm_load_displacement.png", "mpm_discontinuity_jump.png"],
    "mpm-compression-strain-softening": ["mpm_strain_softening_load_displacement.png", "mpm_plastic_shear_strain.png"],
    "pd-consolidation": ["pd_consolidation.png"],
    "pd-unsaturated-consolidation": ["pd_unsaturated_consolidation.png"],
    "pd-active-air-consolidation": ["pd_active_air_consolidation.png"],
    "pd-unsaturated-drying": ["pd_unsaturated_drying.png"],
    "pd-desiccation-cracking": ["pd_desiccation_damage.png"],
    "pd-unsaturated-drainage": ["pd_gravity_drainage.png"],
    "pd-coupled-compression": ["pd_fast_slow_load_curves.png"],
    "pd-coupled-unsaturated-compression": ["pd_wetting_plastic_shear.png"],
    "dem-consolidation": ["dem_consolidation_partition.png"],
    "dem-oedometer": ["dem_force_chains.png"],
    "lsdem-oedometer": ["lsdem_stress_strain.png", "lsdem_modulus_node_spacing.png"],
    "lsdem-oedometer-3d": ["lsdem_grains.png"],
    "image-gem-closed-loop": ["image_gem_stress_partition.png", "image_gem_force_chains.png"],
}


def _type_name(annotation: Any) -> str:
    origin = get_origin(annotation)
    if origin is Literal:
        return " \\| ".join(f"`{a!r}`".replace("'", '"') for a in get_args(annotation))
    if origin in (Union, UnionType):
        args = [a for a in get_args(annotation) if a is not type(None)]
        names = " or ".join(_type_name(a) for a in args if not (isinstance(a, type) and issubclass(a, BaseModel)))
        optional = type(None) in get_args(annotation)
        return (names or "table") + (", optional" if optional else "")
    if origin is not None:
        args = [a for a in get_args(annotation) if a is not type(None)]
        inner = ", ".join(_type_name(a) for a in args if not (isinstance(a, type) and issubclass(a, BaseModel)))
        name = getattr(origin, "__name__", str(origin))
        return f"{name}[{inner}]" if inner else name
    if isinstance(annotation, type):
        return annotation.__name__
    return str(annotation).replace("typing.", "")


def _bounds(info) -> str:
    marks = []
    for item in info.metadata:
        for attr, sign in (("gt", ">"), ("ge", "≥"), ("lt", "<"), ("le", "≤"), ("min_length", "length ≥"),
                           ("max_length", "length ≤")):
            value = getattr(item, attr, None)
            if value is not None:
                marks.append(f"{sign} {value:g}" if isinstance(value, float) else f"{sign} {value}")
    return ", ".join(marks)


def _default(info) -> str:
    if info.is_required():
        return "required"
    value = info.default if info.default is not PydanticUndefined else info.default_factory()
    if isinstance(value, BaseModel):
        return "(table)"
    return f"`{value!r}`".replace("'", '"') if value is not None else "absent"


def _models(annotation: Any) -> list[type[BaseModel]]:
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    found: list[type[BaseModel]] = []
    for arg in get_args(annotation) or ():
        found.extend(_models(arg))
    return found


def _rows(model: type[BaseModel], prefix: str, out: list[str], seen: set) -> None:
    tables = []
    for name, info in model.model_fields.items():
        key = f"{prefix}{name}"
        nested = _models(info.annotation)
        description = (info.description or "").replace("|", "\\|").replace("\n", " ")
        if nested:
            kinds = ", ".join(m.__name__ for m in nested)
            out.append(f"| `{key}` | table ({kinds}) | {_default(info)} | | {description} |")
            tables.append((key, nested))
        else:
            out.append(f"| `{key}` | {_type_name(info.annotation)} | {_default(info)} | {_bounds(info)} | {description} |")
    for key, nested in tables:
        for sub in nested:
            if (key, sub) in seen:
                continue
            seen.add((key, sub))
            tag = [f for f, i in sub.model_fields.items() if get_origin(i.annotation) is Literal and f in ("model", "kind", "type")]
            label = f" — {sub.model_fields[tag[0]].annotation.__args__[0]!r}" if tag and len(nested) > 1 else ""
            out.append("")
            out.append(f"**`[{key}]`**{label} ({sub.__name__}{': ' + sub.__doc__.strip().splitlines()[0] if sub.__doc__ else ''})")
            out.append("")
            out.append("| key | type | default | bounds | description [unit] |")
            out.append("| --- | --- | --- | --- | --- |")
            _rows(sub, f"{key}.", out, seen)


def scenario_reference(kinds: dict[str, tuple[str, str]]) -> str:
    lines = ["# Scenario reference", "",
             "Every scenario kind's keys, generated from the schemas that validate the files (units in brackets in",
             "the descriptions; a table's keys follow it). A file names its kind with `kind = \"...\"`; any key",
             "can be overridden with `--set dotted.key=value`.", ""]
    for kind, (module, cls) in kinds.items():
        model = getattr(importlib.import_module(module), cls)
        lines += [f"## `{kind}`", ""]
        doc = (importlib.import_module(module).__doc__ or "").strip().split("\n\n")[0]
        if doc:
            lines += [doc.replace("\n", " "), ""]
        lines += ["| key | type | default | bounds | description [unit] |", "| --- | --- | --- | --- | --- |"]
        _rows(model, "", lines, set())
        lines.append("")
    return "\n".join(lines) + "\n"


def example_page(name: str, path: Path, figures_dir: Path) -> str:
    text = path.read_text()
    data = tomllib.loads(text)
    intro = []
    for line in text.splitlines():
        if not line.startswith("#"):
            break
        intro.append(line[1:].strip())
    lines = [f"# `{name}`", "", f"{data.get('title', '')} (kind [`{data['kind']}`](scenarios.md#{data['kind']}))", ""]
    if intro:
        lines += [" ".join(intro), ""]
    lines += ["```sh", f"poromech run {name}", "```", ""]
    for figure in EXAMPLE_FIGURES.get(name, []):
        if (figures_dir / figure).exists():
            lines += [f"![{name}](../figures/{figure})", ""]
    from poromech.scenarios.loader import dump_toml, load

    resolved = dump_toml(load(name).model)
    lines += [f"The scenario as it runs, every default filled in and each key commented with its description "
              f"and unit (the file itself is `{path.name}` in the folder `poromech examples` names):", "",
              "```toml", resolved.strip(), "```", ""]
    return "\n".join(lines)


# the API reference: the library's layers, bottom up, each a page of its modules (the scenario
# kinds' own schemas are documented by the scenario reference instead)
API_PACKAGES = {
    "materials": "Constitutive laws as pure kernels: elasticity, Drucker-Prager, Cam-Clay, localisation.",
    "porous_media": "Effective stress, retention, storage, pore air and consolidation closed forms.",
    "reference": "Independent references: Terzaghi, Mandel, Hilf, a 1-D finite-volume Richards/Biot column.",
    "geometry": "Point clouds, bodies from meshes and surfaces, regions, peridynamic families.",
    "conditions": "Conditions on a body's regions: time functions, and method-neutral boundary-value problems.",
    "peridynamics": "Correspondence peridynamics (seed 000): model, solvers, flow, coupling, specimens.",
    "mpm": "The explicit two-phase (u-U) material point method (seed 001).",
    "granular": "Contact stress (seed 002), DEM, level-set DEM, DEM-fluid coupling and GEM.",
    "imaging": "Images to grains to DIC to GEM forces.",
    "calibration": "Fitting consolidation parameters to measurements.",
    "drivers": "The single material-point driver.",
    "stepping": "The shared time/load stepping loop, step control and callbacks.",
    "io": "Result directories, atomic writes, checkpoints.",
    "plots": "The figures the scenario kinds draw.",
    "scenarios": "Loading, validating and running scenarios from Python.",
}
API_MODULES_SKIPPED = ("poromech.scenarios.",)  # kinds: documented by the scenario reference
API_MODULES_KEPT = ("poromech.scenarios.loader", "poromech.scenarios.run", "poromech.scenarios.sweep")


def api_pages() -> dict[str, str]:
    """One page per package with ``automodule`` of each of its public modules, and an index."""
    import pkgutil

    pages = {}
    index = ["# API reference", "",
             "Generated from the docstrings. Units are SI; stress is positive in tension, pore pressure "
             "positive in compression, suction s = p_a - p_w.", "", "```{toctree}", ":maxdepth: 1", ""]
    for package, summary in API_PACKAGES.items():
        name = f"poromech.{package}"
        module = importlib.import_module(name)
        modules = [m.name for m in pkgutil.iter_modules(module.__path__, name + ".") if not m.name.rsplit(".", 1)[1].startswith("_")]
        modules = [m for m in modules if not m.startswith(API_MODULES_SKIPPED) or m in API_MODULES_KEPT]
        lines = [f"# {name}", "", summary, "", "```{eval-rst}", f".. automodule:: {name}", "   :no-members:", ""]
        for m in modules:
            lines += [f".. automodule:: {m}", "   :members:", ""]
        lines += ["```", ""]
        pages[f"api_{package}.md"] = "\n".join(lines)
        index.append(f"api_{package}")
    index += ["```", ""]
    pages["api_index.md"] = "\n".join(index)
    return pages


def generate(app) -> None:
    from poromech.scenarios.loader import KINDS, list_examples

    docs = Path(app.srcdir)
    out = docs / "generated"
    out.mkdir(exist_ok=True)
    pages = {"scenarios.md": scenario_reference(KINDS)}
    names = []
    for name, kind, title, path in list_examples():
        pages[f"example_{name}.md"] = example_page(name, path, docs / "figures")
        names.append((name, title))
    index = ["# Example pages", "", "One page per built-in example, generated from its TOML file.", "",
             "```{toctree}", ":maxdepth: 1", ""] + [f"example_{n}" for n, _ in names] + ["```", ""]
    pages["examples_index.md"] = "\n".join(index)
    if app.config.api_reference:
        pages.update(api_pages())
    else:  # a build that checks links only (tests/unit/test_docs.py): the index, without autodoc's imports
        pages["api_index.md"] = "# API reference\n\nLeft out of this build (``-D api_reference=0``).\n"
    for filename, text in pages.items():
        target = out / filename
        if not target.exists() or target.read_text() != text:  # unchanged pages keep their time stamp
            target.write_text(text)
    for stale in out.glob("*.md"):  # a removed example's or module's page
        if stale.name not in pages and not (stale.name.startswith("api_") and not app.config.api_reference):
            stale.unlink()


def setup(app):
    app.add_config_value("api_reference", True, "env", types=[bool, int])
    app.connect("builder-inited", generate)
    return {"parallel_read_safe": True, "version": "1"}
