"""Faults after a run has started, and the rules that keep `check` and `run` in agreement: a full
disk, a killed writer's temporary file, an unfinished directory rerun, strict JSON, progress off a
terminal, memory refusals, and the schema's unit table covering every number."""

from __future__ import annotations

import errno
import io
import json
import os
import typing

import pytest
from pydantic import BaseModel

from poromech.cli import main
from poromech.io import atomic
from poromech.io.results import ResultWriter
from poromech.progress import Progress
from poromech.resources import MemoryEstimate, parse_bytes
from poromech.scenarios import loader, schema

SMALL_TERZAGHI = ["--set", "output.time_steps=20", "--set", "output.frames=2"]


def partial_files(root):
    return list(root.rglob(f"{atomic.TEMPORARY_PREFIX}*"))


def test_a_full_disk_stops_the_run_with_the_path_and_the_rerun_needs_no_overwrite(tmp_path, monkeypatch, capsys):
    out = tmp_path / "out"
    real_replace = os.replace

    def full_disk(src, dst):
        if str(dst).endswith("settlement.png"):
            raise OSError(errno.ENOSPC, "No space left on device")
        return real_replace(src, dst)

    monkeypatch.setattr(atomic.os, "replace", full_disk)
    assert main(["run", "terzaghi", "--out", str(out), "--quiet", *SMALL_TERZAGHI]) == 2
    err = capsys.readouterr().err
    assert "settlement.png" in err and "No space left on device" in err and "Traceback" not in err
    assert not (out / "summary.json").exists() and not partial_files(out)
    monkeypatch.setattr(atomic.os, "replace", real_replace)
    assert main(["run", "terzaghi", "--out", str(out), "--quiet", *SMALL_TERZAGHI]) == 0
    assert "held an unfinished run" in capsys.readouterr().err
    assert (out / "figures" / "settlement.png").stat().st_size > 0
    # a complete run is not replaced without --overwrite
    assert main(["run", "terzaghi", "--out", str(out), "--quiet", *SMALL_TERZAGHI]) == 2
    assert "holds a complete run" in capsys.readouterr().err


def test_a_killed_writers_temporary_file_does_not_survive_the_next_run(tmp_path):
    out = tmp_path / "out"
    assert main(["run", "terzaghi", "--out", str(out), "--quiet", *SMALL_TERZAGHI]) == 0
    (out / "summary.json").unlink()  # as if the run had been killed while it drew a figure
    stale = out / "figures" / f"{atomic.TEMPORARY_PREFIX}isochrones.png.x1y2z3.png"
    stale.write_bytes(b"")
    (out / "checkpoints").mkdir()
    (out / "checkpoints" / "run.npz").write_bytes(b"not a checkpoint")
    assert main(["run", "terzaghi", "--out", str(out), "--quiet", *SMALL_TERZAGHI]) == 0
    assert not partial_files(out) and not any((out / "checkpoints").iterdir())


def test_resume_removes_temporary_files(tmp_path, capsys):
    out = tmp_path / "out"
    args = ["--set", "column.spacing=0.01", "--set", "column.height=0.1", "--set", "time_factors=[0.05]"]
    assert main(["run", "pd-consolidation", "--out", str(out), "--quiet", *args]) == 0
    (out / "summary.json").unlink()
    (out / "fields" / f"{atomic.TEMPORARY_PREFIX}frame_00001.vtu.abc.vtu").write_bytes(b"")
    assert main(["run", "--resume", str(out), "--quiet"]) == 0
    assert "no checkpoint yet" in capsys.readouterr().err
    assert not partial_files(out)


def test_summary_is_strict_json_with_the_reason_beside_a_non_finite_value(tmp_path):
    writer = ResultWriter(tmp_path)
    writer.json("summary.json", {"peak_Pa": float("nan"), "curve": [1.0, float("inf")], "fine": 2.0})
    text = (tmp_path / "summary.json").read_text()
    data = json.loads(text, parse_constant=lambda c: pytest.fail(f"{c} is not JSON"))
    assert data["peak_Pa"] is None and "nan" in data["peak_Pa_note"]
    assert data["curve"] == [1.0, None] and "inf" in data["curve_note"] and data["fine"] == 2.0


def test_a_title_wider_than_its_column_is_wrapped_to_fit_and_a_short_one_is_kept(tmp_path):
    from poromech.plots.style import new_figure

    # twice a seed panel's title: far wider than half the figure in any font
    long = "MPM saturated panel between rigid plates, strong decohesion (seed 001 Fig. 2b), " * 2
    long = long.strip()
    fig, (left, right) = new_figure(ncols=2)
    left.set_title("short")
    right.set_title(long)
    titles = [left.title, right.title]
    renderer = fig.canvas.get_renderer()
    ResultWriter(tmp_path).figure("f.png", fig)
    assert titles[0].get_text() == "short"
    lines = titles[1].get_text().splitlines()
    assert len(lines) > 1 and " ".join(lines) == long
    assert titles[1].get_window_extent(renderer).width <= fig.get_figwidth() * fig.dpi / 2
    assert (tmp_path / "f.png").exists()


def test_progress_off_a_terminal_is_plain_lines_written_as_the_task_goes():
    stream = io.StringIO()
    progress = Progress(plain=True, stream=stream, interval_s=0.0)
    with progress.task("PD compression", total=4) as advance:
        advance(1, info="eps 0.1%")
        assert "1/4 (25%)" in stream.getvalue() and "eps 0.1%" in stream.getvalue()  # seen before the task ends
        advance(3)
    lines = stream.getvalue().splitlines()
    assert lines[0] == "poromech: PD compression: started, 4 to do"
    assert lines[-1].startswith("poromech: PD compression: 4/4 (100%)") and lines[-1].endswith("(done)")
    assert all(len(line) < 100 for line in lines)


def test_progress_off_a_terminal_is_quiet_between_intervals():
    stream = io.StringIO()
    with Progress(plain=True, stream=stream, interval_s=3600.0).task("MPM wave", total=1000) as advance:
        for _ in range(1000):
            advance()
    assert len(stream.getvalue().splitlines()) == 2  # started, done: fast tasks do not flood a log


def test_progress_bars_nest_in_one_display_and_a_stopped_task_is_not_done():
    """On a terminal a study's total and its running cases are rows of one display (rich allows
    one live display at a time); a finished case leaves one line, a stopped one says so."""
    stream = io.StringIO()
    progress = Progress(plain=False, stream=stream)
    with progress.task("study of 2 cases", total=2) as total:
        with progress.task("case a", total=3) as advance:
            advance(3, info="eps 1%")
        total(1)
        with pytest.raises(RuntimeError), progress.task("case b", total=3) as advance:
            advance(1)
            raise RuntimeError("diverged")
        total(1)
    text = stream.getvalue()
    assert "case a: done after 0:00:00; eps 1%" in text and "case b: stopped after" in text
    assert "study of 2 cases" in text and progress._bar is None  # the display ended with the outermost task
    plain = io.StringIO()
    with pytest.raises(RuntimeError), Progress(plain=True, stream=plain).task("case c", total=3):
        raise RuntimeError("diverged")
    assert "(done)" not in plain.getvalue()


def test_memory_refusal_names_the_estimate_the_key_and_the_memory(monkeypatch, capsys):
    monkeypatch.setenv("POROMECH_MEMORY_LIMIT", "600MB")
    with pytest.raises(loader.ScenarioError) as caught:
        loader.load("pd-consolidation", ["column.spacing=0.00125"])
    message = str(caught.value)
    assert "column.spacing: the run would need about" in message and "600 MB of memory available" in message
    monkeypatch.delenv("POROMECH_MEMORY_LIMIT")
    assert main(["check", "pd-consolidation"]) == 0
    assert "its arrays need about" in capsys.readouterr().err


def test_memory_estimates_add_and_sizes_parse():
    total = MemoryEstimate({"bonds": 2e9}, "specimen.spacing") + MemoryEstimate({"bonds": 1e9, "points": 1e9})
    assert total.total == 4e9 and total.size_key == "specimen.spacing"
    assert total.refusal(available=1e12) is None and "4 GB" in total.refusal(available=3e9)
    assert parse_bytes("4GB") == 4e9 and parse_bytes("512MiB") == 512 * 2**20
    with pytest.raises(ValueError):
        parse_bytes("lots")


def _models(model: type[BaseModel], seen: set) -> None:
    if model in seen:
        return
    seen.add(model)
    for field in model.model_fields.values():
        for inner in loader._models_in(field.annotation):
            _models(inner, seen)


def _float_fields(model: type[BaseModel]):
    for name, field in model.model_fields.items():
        if float in schema._leaf_types(field.annotation):
            yield name, field


def test_every_number_of_every_schema_has_a_unit_with_an_admissible_magnitude():
    import importlib

    seen: set = set()
    for module, cls in loader.KINDS.values():
        _models(getattr(importlib.import_module(module), cls), seen)
    swept = {"SweepSpec.values", "SweepSpec.keys"}  # each value is validated as the key it varies, with its unit
    missing = [f"{m.__name__}.{name}" for m in seen for name, field in _float_fields(m)
               if schema.unit_of(field.description) is None and f"{m.__name__}.{name}" not in swept]
    assert not missing, f"fields without a [unit] in their description: {missing}"


def test_every_kind_has_a_preflight():
    import importlib

    for module, _ in loader.KINDS.values():
        assert callable(getattr(importlib.import_module(module), "preflight", None)), module
    assert typing.get_type_hints(loader.Scenario)["memory"] is MemoryEstimate
