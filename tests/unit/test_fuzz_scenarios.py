"""A property-based fuzzer over every kind's scenario schema (Hypothesis).

From a small case of each kind, it changes one or two keys (those of the resolved scenario, so
defaults are fuzzed too) to a drawn value: NaN, +-inf, 0, -1, huge, tiny, a boolean, a string, an
empty list or table, or a value near the original (x 0.5 to 2, +-1 for counts, a list reordered),
writes the scenario as TOML and runs ``poromech run`` on it in this process. The run must either
refuse it (exit 2, one message, nothing written), stop with a solver's message (exit 3), or
complete (exit 0) with a strict-JSON summary whose every figure is finite or, where it could not
be measured, null with a note saying why, and CSV files of finite numbers; never a traceback,
never past a time limit.

The budget is fixed and small (a derandomised search, ``POROMECH_FUZZ_EXAMPLES`` examples per
kind, 3 by default); ask for a long run with e.g. ``POROMECH_FUZZ_EXAMPLES=200 pytest -m slow -k
fuzz``.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import signal
from pathlib import Path

import meshio  # noqa: F401  imported here: importing it draws from `random`, which Hypothesis flags inside a strategy
import pytest
import tomlkit
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from poromech.cli import main
from poromech.scenarios import loader

pytestmark = pytest.mark.slow

EXAMPLES_PER_KIND = int(os.environ.get("POROMECH_FUZZ_EXAMPLES", "3"))
SECONDS_PER_CASE = float(os.environ.get("POROMECH_FUZZ_SECONDS", "60"))

# kind: (built-in example, overrides that make it a small case of a second or two, keys removed)
SMALL_CASES = {
    "terzaghi": ("terzaghi", ["output.time_steps=20", "output.points=11", "output.frames=2"], []),
    "consolidation-fit": ("consolidation-fit", ["curve_points=20"], []),
    "material-point": ("mcc-drained-nc", [], []),
    "pd-compression": ("pd-compression-coarse", ["specimen.spacing=0.01", "specimen.horizon=0.03", "loading.steps=2",
                                                 "loading.final_axial_strain=0.004", "output.snapshot_strains=[0.004]",
                                                 "numerics.max_iterations=2000"], []),
    "pd-consolidation": ("pd-consolidation", ["column.spacing=0.01", "column.height=0.1", "time_factors=[0.05, 0.2]"], []),
    "pd-unsaturated-flow": ("pd-unsaturated-drainage", ["column.spacing=0.02", "column.length=0.2", "times=[100.0]"], []),
    "pd-desiccation": ("pd-desiccation-cracking", ["layer.length=0.01", "layer.thickness=0.004", "times=[50.0]"], []),
    "dem-oedometer": ("dem-oedometer", ["packing.small_count=8", "packing.large_count=2", "loading.steps=200",
                                      "loading.record_every=20"], []),
    "dem-consolidation": ("dem-consolidation", ["packing.small_count=20", "packing.large_count=4", "load.steps=400",
                                                "load.record_every=100"], []),
    "lsdem-oedometer": ("lsdem-oedometer", ["level_set.node_spacing=0.002", "packing.growth_stages=2", "packing.growth_steps=100",
                                          "loading.steps=120", "loading.record_every=20", "loading.relax_tolerance=1e-3"], ["sweep"]),
    "image-gem": ("image-gem-closed-loop", ["synthetic.packing.small_count=10", "synthetic.packing.large_count=2",
                                            "synthetic.image_steps=[1000]", "gem.samples=0"], []),
    "gem": ("gem-closed-loop", ["closed_loop.packing.small_count=10", "closed_loop.packing.large_count=2", "samples=0"], []),
    "mpm-consolidation": ("mpm-consolidation", ["grid.spacing=0.1", "output.time_factors=[0.1]", "output.records=10"], []),
    "mpm-compression": ("mpm-compression", ["grid.spacing=0.1", "plates.final_displacement=0.004", "output.records=5",
                                            "output.frames=1", "output.snapshot_displacements=[0.004]"], ["sweep"]),
    "problem": ("strip-footing", ["discretization.spacing=0.125", "loading.steps=4", "loading.duration=0.05"], ["sweep"]),
    "mpm-wave": ("mpm-wave", ["grid.spacing=0.1", "column.height=2.0", "column.probe_depths=[0.5, 1.0]", "records=10"], []),
}

SPECIAL_VALUES = [math.nan, math.inf, -math.inf, 0, 0.0, -1, -1.0, 1e300, -1e300, 1e-300, 10**12, True, False, "text", [],
                  {}, [math.nan], [1.0, 1.0]]


def resolved_case(kind: str) -> tuple[dict, Path]:
    """The small case of ``kind`` as the plain dict of its resolved scenario, and its folder."""
    example, overrides, removed = SMALL_CASES[kind]
    scenario = loader.load(example, overrides)
    data = tomlkit.parse(loader.dump_toml(scenario.model)).unwrap()
    for key in removed:
        data.pop(key, None)
    return data, scenario.base_dir


def leaves(data: dict, prefix: tuple = ()) -> list[tuple]:
    """Paths of the values to fuzz (not tables, not ``kind``)."""
    found = []
    for key, value in data.items():
        if key == "kind" and not prefix:
            continue
        if isinstance(value, dict):
            found += leaves(value, prefix + (key,))
        elif isinstance(value, list) and value and isinstance(value[0], dict):
            for i, item in enumerate(value):
                found += leaves(item, prefix + (key, i))
        else:
            found.append(prefix + (key,))
    return found


def near(value):
    """A strategy of values near ``value``: what a user would plausibly change it to."""
    if isinstance(value, bool):
        return st.just(not value)
    if isinstance(value, int):
        return st.sampled_from([value - 1, value + 1, 2 * value, value // 2])
    if isinstance(value, float):
        return st.floats(0.5, 2.0).map(lambda f: value * f)
    if isinstance(value, list) and value and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
        return st.one_of(st.permutations(value), st.lists(st.floats(0.5, 2.0), min_size=len(value), max_size=len(value))
                         .map(lambda fs: [v * f for v, f in zip(value, fs)]))
    return st.just(value)


@st.composite
def mutated_case(draw, kind: str):
    data, base_dir = resolved_case(kind)
    paths = leaves(data)
    chosen = draw(st.lists(st.sampled_from(paths), min_size=1, max_size=2, unique=True))
    changes = {}
    for path in chosen:
        node = data
        for part in path[:-1]:
            node = node[part]
        value = draw(st.one_of(st.sampled_from(SPECIAL_VALUES), near(node[path[-1]])))
        node[path[-1]] = value
        changes[".".join(map(str, path))] = value
    return data, base_dir, changes


class CaseTimeout(Exception):
    pass


def _alarm(signum, frame):
    raise CaseTimeout


def check_outcome(out: Path, status: int, err: str, changes: dict) -> None:
    where = f"changes {changes!r}: exit {status}\n{err}"
    assert "Traceback" not in err, where
    if status == 2:
        assert not out.exists(), f"refused after writing files: {where}"
        assert err.startswith("poromech: error: "), where
        return
    if status == 3:
        assert "the run stopped" in err, where
        return
    assert status == 0, where
    summary = json.loads((out / "summary.json").read_text(), parse_constant=lambda c: pytest.fail(f"{c} in summary: {where}"))
    unexplained = [k for k, v in _items(summary) if k.endswith("_note") and str(v).startswith("not finite")]
    assert not unexplained, f"non-finite figures {unexplained}: {where}"
    for csv in out.rglob("*.csv"):
        text = csv.read_text().lower()
        assert "nan" not in text.replace("case", "") and "inf" not in text, f"non-finite values in {csv.name}: {where}"


def _items(value) -> list[tuple[str, object]]:
    """Every (key, value) pair of nested tables and lists."""
    if isinstance(value, dict):
        return list(value.items()) + [kv for v in value.values() for kv in _items(v)]
    if isinstance(value, list):
        return [kv for v in value for kv in _items(v)]
    return []


@pytest.mark.parametrize("kind", sorted(SMALL_CASES))
def test_fuzzed_scenarios_are_refused_or_run_cleanly(kind, tmp_path_factory):
    @settings(max_examples=EXAMPLES_PER_KIND, derandomize=True, deadline=None, database=None,
              suppress_health_check=list(HealthCheck), print_blob=True)
    @given(mutated_case(kind))
    def fuzz(case):
        data, base_dir, changes = case
        if kind == "consolidation-fit" and isinstance(data.get("data", {}).get("file"), str):
            data["data"]["file"] = str(base_dir / data["data"]["file"])  # the example's data stay where they are
        folder = tmp_path_factory.mktemp(kind)
        scenario = folder / "scenario.toml"
        scenario.write_text(tomlkit.dumps(data))
        out = folder / "out"
        err = io.StringIO()
        previous = signal.signal(signal.SIGALRM, _alarm)
        signal.setitimer(signal.ITIMER_REAL, SECONDS_PER_CASE)
        try:
            with contextlib.redirect_stderr(err):
                status = main(["run", str(scenario), "--out", str(out), "--quiet"])
        except CaseTimeout:
            pytest.fail(f"changes {changes!r}: still running after {SECONDS_PER_CASE:g} s")
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, previous)
        event(f"exit {status}")
        outcomes[status] = outcomes.get(status, 0) + 1
        check_outcome(out, status, err.getvalue(), changes)

    outcomes: dict[int, int] = {}
    try:
        fuzz()
    finally:  # shown with `pytest -s`: how the drawn cases ended
        print(f"\nfuzzed {kind}: {sum(outcomes.values())} runs; " + ", ".join(f"exit {k}: {v}" for k, v in sorted(outcomes.items())))


def test_every_kind_has_a_small_case():
    assert set(SMALL_CASES) == set(loader.KINDS)
